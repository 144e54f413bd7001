// dfm eval CHECKPOINT [--data DIR] [--pairs FILE | --test | --val | --val-of CONFIG] [--zoomout K0:K1] [--out DIR]
//
// Pairs: --test (default) all i < j of the test list; --pairs FILE; --val the validation pairs of
// the checkpoint's config (data.val_list / data.val_last, eval.val_pairs: dataset_val_pairs, the
// pairs dfm train validates on), --val-of CONFIG those of another config.
// For each pair (src, tgt): both shapes' features from the trained network, the FM layer
// (C_tgt→src), the point map src → tgt (nearest neighbours in the spectral embedding),
// optional ZoomOut, and the mean geodesic error (×100, normalised by sqrt(area of tgt))
// when both shapes have ground truth. Prints a table and the mean; writes the PCK curve
// (pck.csv, pck.png) and errors.csv into --out DIR (default: runs/eval/<checkpoint name>), and
// with --out also DIR/<src>__<tgt>.map (one line per src vertex: the matched tgt vertex,
// 0-based) and coloured PLY meshes of both shapes. The outputs are staged (staged_dir.h): a
// failure anywhere leaves none of them, and no new empty directory.
// Under mpirun -np N (dist.h) the pairs, sorted by target, are split into N contiguous blocks:
// each rank computes its block's maps and errors, sends them to rank 0, and rank 0 alone writes
// the outputs and prints, the same files as one process. Every rank computes the features of
// all the shapes involved. The maps are written after all are computed, so rank 0 (or the one
// process) holds every pair's map until then: V_src ints a pair (190 FAUST_r pairs: 3.8 MB).
#include <cblas.h>  // OpenBLAS's, which declares openblas_set_num_threads
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/png_plot.h"
#include "core/timer.h"
#include "fmap/eval.h"
#include "fmap/zoomout.h"
#include "fmap/zoomout_range.h"
#include "geom/mesh_io.h"
#include "train/cli_args.h"
#include "train/cli_callbacks.h"
#include "train/commands.h"
#include "train/adapt.h"
#include "train/config.h"
#include "train/data_dir.h"
#include "train/dataset.h"
#include "train/dist.h"
#include "train/fsutil.h"
#include "train/ops_provider.h"
#include "train/pipeline.h"
#include "train/progress.h"
#include "train/staged_dir.h"
#include "viz/map_colours.h"
#include "viz/pair_image.h"

#define PCK_POINTS 101

// The mesh in its original coordinates (undoing the unit-area normalisation).
static int original_mesh(Mesh *out, const Shape *s) {
    if (mesh_copy(out, &s->mesh)) return -1;
    for (int v = 0; v < out->nv; v++)
        for (int c = 0; c < 3; c++) out->verts[3 * v + c] = out->verts[3 * v + c] / s->norm.scale + s->norm.center[c];
    return 0;
}

static int write_pair_outputs(const char *dir, const Shape *src, const Shape *tgt, const int *p2p, DfmError *err) {
    char path[4200 + 300];
    size_t cap = (size_t)src->mesh.nv * 12 + 1, len = 0;
    char *txt = malloc(cap);
    if (!txt) return dfm_error_set(err, "out of memory");
    for (int v = 0; v < src->mesh.nv; v++) len += (size_t)snprintf(txt + len, cap - len, "%d\n", p2p[v]);
    snprintf(path, sizeof path, "%s/%s__%s.map", dir, src->name, tgt->name);
    int rc = fs_write_atomic(path, txt, len, err);
    free(txt);
    if (rc) return rc;
    uint8_t *cs = malloc((size_t)src->mesh.nv * 3), *ct = malloc((size_t)tgt->mesh.nv * 3);
    Mesh ms = {0}, mt = {0};
    if (!cs || !ct || original_mesh(&ms, src) || original_mesh(&mt, tgt) ||
        (viz_coordinate_colours(cs, &src->mesh), viz_colours_through_map(ct, cs, p2p, src->mesh.nv, &tgt->mesh, err))) {
        rc = dfm_error_set(err, "out of memory");
    } else {
        snprintf(path, sizeof path, "%s/%s__%s.src.ply", dir, src->name, tgt->name);
        rc = mesh_write_ply(path, &ms, cs, err);
        snprintf(path, sizeof path, "%s/%s__%s.tgt.ply", dir, src->name, tgt->name);
        if (!rc) rc = mesh_write_ply(path, &mt, ct, err);
    }
    mesh_free(&ms);
    mesh_free(&mt);
    free(cs);
    free(ct);
    return rc;
}

typedef struct PairOut {
    int src, tgt;
    int order;        // position in the pairs list
    double err_x100;  // NAN without ground truth
    double sym_x100;  // against the symmetric ground truth; NAN without it
    double seconds;
    double *errors;   // (n_gt) per-point errors, or NULL
    int n_err;
    int *p2p;         // (V_src) the map, until the outputs are written
} PairOut;

// Ranks > 0 send the results of their pairs to rank 0 (in pair order), which receives those it
// did not compute. One process: nothing to do. Returns 0 or -1 with err.
static int gather_pair_results(const Dist *d, PairOut *po, int n_pairs, const Dataset *ds, DfmError *err) {
    for (int q = 0; q < n_pairs && d->size > 1; q++) {
        int owner = dist_block_owner(n_pairs, d->size, q);
        if (owner == 0 || (d->rank != 0 && d->rank != owner)) continue;
        size_t nv = (size_t)ds->shapes[po[q].src].mesh.nv;
        double head[4] = {po[q].err_x100, po[q].sym_x100, po[q].seconds, po[q].n_err};
        if (d->rank == owner) {
            if (dist_send(d, head, sizeof head, 0, err) || dist_send(d, po[q].p2p, nv * sizeof(int), 0, err) ||
                (po[q].n_err > 0 && dist_send(d, po[q].errors, (size_t)po[q].n_err * sizeof(double), 0, err)))
                return -1;
            continue;
        }
        if (dist_recv(d, head, sizeof head, owner, err)) return -1;
        po[q].err_x100 = head[0], po[q].sym_x100 = head[1], po[q].seconds = head[2], po[q].n_err = (int)head[3];
        po[q].p2p = malloc(nv * sizeof(int));
        po[q].errors = po[q].n_err > 0 ? malloc((size_t)po[q].n_err * sizeof(double)) : NULL;
        if (!po[q].p2p || (po[q].n_err > 0 && !po[q].errors)) return dfm_error_set(err, "out of memory");
        if (dist_recv(d, po[q].p2p, nv * sizeof(int), owner, err) ||
            (po[q].n_err > 0 && dist_recv(d, po[q].errors, (size_t)po[q].n_err * sizeof(double), owner, err)))
            return -1;
    }
    return 0;
}

// By target, then source (the order dataset_val_pairs gives and dfm train's validation sums in).
static int cmp_by_tgt(const void *a, const void *b) {
    const PairOut *x = a, *y = b;
    if (x->tgt != y->tgt) return x->tgt - y->tgt;
    if (x->src != y->src) return x->src - y->src;
    return x->order - y->order;
}

// Which pairs: --test, --val and --val-of CONFIG; the last one given counts.
typedef struct PairsChoice {
    const char *pairs_file, *val_of;
    bool val;
} PairsChoice;

static int choose_pairs(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    PairsChoice *p = o->target;
    p->pairs_file = !strcmp(o->name, "pairs") ? value : NULL;
    p->val_of = !strcmp(o->name, "val-of") ? value : NULL;
    p->val = !strcmp(o->name, "val") || p->val_of;
    return value && !*value ? -1 : 0;
}

int cmd_eval(int argc, char **argv) {
    const char *data = NULL, *out_dir_arg = NULL;
    PairsChoice pc = {0};
    CliKRange zr = {0};
    int n_render = 0;
    AdaptParams adapt = {0};
    int pointmap = -1;  // --pointmap; -1: the checkpoint's eval.pointmap
    int fmap_k = 0;     // --fmap-k; 0: the checkpoint's (eval.fmap_k, else fmap.k)
    double fmap_mu = -1;     // --fmap-mu; -1: the checkpoint's
    int fmap_symmetric = -1;  // --fmap-symmetric on|off; -1: the checkpoint's
    VizPairImageOptions vopt = viz_pair_image_defaults();
    const CliOption options[] = {
        {"data", 0, CLI_STRING, &data, "DIR",
         "the dataset (default: the one the checkpoint was trained on; when that directory\n"
         "is gone, $DFM_DATA/<its name>, see below)",
         .what = "a dataset directory"},
        {"pairs", 0, CLI_CALL, &pc, "FILE", "the pairs: 'src tgt' shape names, one pair a line", .call = choose_pairs,
         .what = "a file of pairs"},
        {"test", 0, CLI_CALL, &pc, NULL, "all pairs i < j of the test list (the default)", .call = choose_pairs},
        {"val", 0, CLI_CALL, &pc, NULL,
         "the validation pairs of the checkpoint's config (data.val_last or data.val_list,\n"
         "eval.val_pairs): the pairs dfm train validated on", .call = choose_pairs},
        {"val-of", 0, CLI_CALL, &pc, "CONFIG", "the validation pairs of another config (a .yaml file)",
         .call = choose_pairs, .what = "a config file"},
        {"zoomout", 0, CLI_KRANGE, &zr, "K0:K1",
         "refine each map with ZoomOut from K0 to K1 eigenfunctions (K0 <= fmap.k,\n"
         "K1 <= model.k_eig; default: the checkpoint's eval.zoomout; none: no ZoomOut)",
         .what = FMAP_ZOOMOUT_RANGE_RULE " or none"},
        {"pointmap", 0, CLI_CALL, &pointmap, "FROM",
         "FROM fmap or features: the point map from the functional map (nearest neighbours\n"
         "in the spectral embedding) or from the features (cosine nearest neighbours, as\n"
         "ULRSSM); with ZoomOut, its starting map (default: the checkpoint's eval.pointmap)",
         .call = cli_pointmap_option, .what = "fmap or features"},
        {"fmap-k", 0, CLI_INT, &fmap_k, "K",
         "solve the functional map at K x K from the same features (2 <= K <= model.k_eig;\n"
         "default: the checkpoint's eval.fmap_k, else its fmap.k)",
         .lo = 2, .hi = 1024, .what = "a map size in [2, 1024]"},
        {"fmap-mu", 0, CLI_REAL, &fmap_mu, "MU",
         "solve the functional map the point map is read from with the regularisation\n"
         "weight MU (default: the checkpoint's eval.fmap_mu, else its fmap.mu; training and\n"
         "--adapt keep fmap.mu)",
         .lo = 0, .hi = 1e6, .what = "a weight in [0, 1e6]"},
        {"fmap-symmetric", 0, CLI_CALL, &fmap_symmetric, "ON|OFF",
         "on: the point map's C_tgt->src is the mean of the layer's C_tgt->src and the\n"
         "transpose of its C_src->tgt (default: the checkpoint's eval.fmap_symmetric)",
         .call = cli_on_off_option, .what = "on or off"},
        {"adapt", 0, CLI_INT, &adapt.steps, "N",
         "fine-tune a copy of the network on each pair for N steps of the model's\n"
         "unsupervised loss before its map is taken (test-time adaptation; the weights are\n"
         "restored for the next pair)",
         .lo = 0, .hi = 100000, .what = "a number of steps in [0, 100000]"},
        {"adapt-lr", 0, CLI_REAL, &adapt.lr, "LR", "its constant learning rate (default: the checkpoint's optim.lr)",
         .lo = 0, .hi = 1, .open = true, .what = "a learning rate in (0, 1)"},
        {"adapt-set", 0, CLI_CALL, &adapt, "KEY=VALUE", ADAPT_SET_HELP, .call = adapt_set_option,
         .what = "loss.KEY=VALUE"},
        {"out", 0, CLI_STRING, &out_dir_arg, "DIR",
         "write the point maps (DIR/<src>__<tgt>.map), coloured PLY meshes, errors.csv\n"
         "and the PCK curve (pck.csv, pck.png) into DIR; without --out only errors.csv\n"
         "and the PCK curve, into runs/eval/<checkpoint name>", .what = "a directory"},
        {"render", 0, CLI_INT, &n_render, "N",
         "draw the first N pairs (in the order of the pairs list) as DIR/<src>__<tgt>.png:\n"
         "source and target from the front and the back, the target coloured through the\n"
         "map by the source's colours (its normalised coordinates as RGB)",
         .lo = 0, .hi = 1000000, .what = "a number of pairs >= 0"},
        {"render-up", 0, CLI_CALL, &vopt, "AXIS", VIZ_RENDER_UP_HELP, .call = cli_render_option,
         .what = VIZ_RENDER_UP_VALUES},
        {"render-front", 0, CLI_CALL, &vopt, "SIDE", VIZ_RENDER_FRONT_HELP, .call = cli_render_option,
         .what = VIZ_RENDER_FRONT_VALUES},
        {"render-width", 0, CLI_INT, &vopt.width, "W", VIZ_RENDER_WIDTH_HELP, .lo = 800, .hi = 8000,
         .what = "a width in pixels, 800..8000"},
    };
    const CliCommand cmd = {
        .name = "eval",
        .synopsis = "CHECKPOINT [--data DIR] [--pairs FILE | --test | --val | --val-of CONFIG] [--zoomout K0:K1]\n"
                    "                [--pointmap FROM] [--fmap-k K] [--fmap-mu MU] [--fmap-symmetric ON|OFF]\n"
                    "                [--adapt N [--adapt-lr LR] [--adapt-set loss.KEY=VALUE]] [--out DIR]\n"
                    "                [--render N [--render-up AXIS] [--render-front SIDE] [--render-width W]]",
        .about = "Evaluates a checkpoint on pairs of shapes: for each pair both shapes' features from the\n"
                 "trained network, the FM layer, the point map src -> tgt, optional ZoomOut, and the mean\n"
                 "geodesic error (x100, normalised by sqrt(area of tgt)) where both shapes have ground truth.\n"
                 "Of --pairs, --test, --val and --val-of the last one given counts.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .notes = DATA_DIR_RULE_HELP ".",
        .max_pos = 1,
        .pos_names = "CHECKPOINT",
    };
    const char *pos[1];
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    if (prc != CLI_CONTINUE) return prc;
    const char *ckpt = n_pos ? pos[0] : NULL;
    if (!ckpt) return cli_usage_error(&cmd, "no checkpoint given (usage: dfm eval CHECKPOINT [options])");
    const char *pairs_file = pc.pairs_file, *val_of = pc.val_of;
    const bool val = pc.val;
    DfmError err = {0};
    PipelineModel model;
    if (pipeline_model_open(&model, ckpt, &err)) {
        fprintf(stderr, "dfm eval: %s\n", err.msg);
        pipeline_model_free(&model);
        return 1;
    }
    if (pointmap >= 0) model.cfg.eval.pointmap = pointmap;
    if ((fmap_k > 0 && pipeline_model_set_fmap_k(&model, fmap_k, &err)) ||
        pipeline_model_set_fmap_solve(&model, fmap_mu, fmap_symmetric, &err)) {
        fprintf(stderr, "dfm eval: %s\n", err.msg);
        pipeline_model_free(&model);
        return 2;
    }
    if (adapt_configure(&model.cfg, &adapt, &err)) {  // --adapt-set: loss keys, read by the adaptation only
        fprintf(stderr, "dfm eval: %s\n", err.msg);
        pipeline_model_free(&model);
        return 2;
    }
    const DfmConfig cfg = model.cfg;
    const bool from_features = cfg.eval.pointmap == CFG_POINTMAP_FEATURES;
    // The config that defines the validation split (--val: the checkpoint's).
    DfmConfig vcfg = cfg;
    if (val_of && (config_defaults(&vcfg), config_load_file(&vcfg, val_of, &err))) {
        fprintf(stderr, "dfm eval: --val-of: %s\n", err.msg);
        pipeline_model_free(&model);
        return 1;
    }
    if (val && !vcfg.data.val_list[0] && vcfg.data.val_last == 0) {
        fprintf(stderr, "dfm eval: --val: %s has no validation split (data.val_last or data.val_list); give one with "
                        "--val-of CONFIG.yaml or use --pairs FILE\n", val_of ? val_of : ckpt);
        pipeline_model_free(&model);
        return 2;
    }
    int k0 = cfg.eval.zoomout_k0, k1 = cfg.eval.zoomout_k1;
    if (zr.given) k0 = zr.k0, k1 = zr.k1;
    if (pipeline_zoomout_check(&cfg, k0, k1, &err)) {
        fprintf(stderr, "dfm eval: --zoomout: %s\n", err.msg);
        pipeline_model_free(&model);
        return 2;
    }
    char dir[4096];  // --data, else the checkpoint's data.dir; found by the rule of data_dir.h
    if (data_dir_resolve(dir, sizeof dir, data ? data : cfg.data.dir, &err) < 0) {
        fprintf(stderr, "dfm eval: %s\n", err.msg);
        pipeline_model_free(&model);
        return 1;
    }
    char out_dir[4096];
    if (out_dir_arg) {
        snprintf(out_dir, sizeof out_dir, "%s", out_dir_arg);
    } else {
        // runs/eval/<checkpoint file name without extension>
        const char *base = strrchr(ckpt, '/');
        base = base ? base + 1 : ckpt;
        const char *dot = strrchr(base, '.');
        int l = dot && dot != base ? (int)(dot - base) : (int)strlen(base);
        snprintf(out_dir, sizeof out_dir, "runs/eval/%.*s", l, base);
    }

    Dist dist;  // under mpirun: the pairs shared between the ranks, rank 0 writes and prints
    if (dist_init(&dist, &err)) {
        fprintf(stderr, "dfm eval: %s\n", err.msg);
        pipeline_model_free(&model);
        return 1;
    }
    bool root = dist.rank == 0;
    if (!root && !freopen("/dev/null", "w", stdout)) {
        fprintf(stderr, "dfm eval (rank %d): cannot send the output of this rank to /dev/null\n", dist.rank);
        dist_abort(&dist, 1);
    }
    int rc = 1;
    Dataset ds;
    bool ds_open = false;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ops_provider_init(&prov, &pctx, cfg.data.cache_dir);
    ShapeData *sd = NULL;
    real **feat_data = NULL;  // per shape: A (k, P), copied out of the graph
    real **full_feat = NULL;  // per shape: F (V, P) with eval.pointmap: features
    int *pairs = NULL, n_pairs = 0;
    PairOut *po = NULL;
    FmapPairResult *res = NULL;
    FmapGeoTable tab;  // geodesics on the current target (freed on every path)
    memset(&tab, 0, sizeof tab);
    StagedDir stage;   // every output goes here first, then into out_dir at the end (all or none)
    memset(&stage, 0, sizeof stage);

    if (dataset_open(&ds, dir, val ? vcfg.data.train_list : cfg.data.train_list, cfg.data.test_list, &err)) {
        if (!data) {
            DfmError e2 = {0};
            dfm_error_set(&e2, "%s (the dataset this checkpoint was trained on; pass --data DIR or set DFM_DATA)",
                          err.msg);
            err = e2;
        }
        goto done;
    }
    ds_open = true;
    if (val ? dataset_split_validation(&ds, vcfg.data.val_list, vcfg.data.val_last, &err) ||
                  dataset_val_pairs(&ds, vcfg.eval.val_pairs, vcfg.train.seed, &pairs, &n_pairs, &err)
            : pairs_file ? dataset_read_pairs(&ds, pairs_file, &pairs, &n_pairs, &err)
                         : dataset_test_pairs(&ds, &pairs, &n_pairs, &err))
        goto done;
    // The shapes involved.
    int *used = malloc((size_t)ds.n * sizeof *used), n_used = 0;
    char *is_used = calloc((size_t)ds.n, 1);
    if (!used || !is_used) {
        free(used);
        free(is_used);
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    for (int q = 0; q < 2 * n_pairs; q++)
        if (!is_used[pairs[q]]) {
            is_used[pairs[q]] = 1;
            used[n_used++] = pairs[q];
        }
    free(is_used);
    printf("evaluating %s on %d pairs of %d shapes from %s%s", ckpt, n_pairs, n_used, dir, k1 ? " with ZoomOut" : "");
    if (adapt.steps > 0) printf(", each pair adapted for %d steps", adapt.steps);
    printf("\n");
    int lrc = dataset_load(&ds, used, n_used, false, &err);
    if (!lrc) lrc = dataset_precompute(&ds, used, n_used, cfg.model.k_eig, &prov, true, stdout, &err);
    if (lrc) {
        free(used);
        goto done;
    }
    // Features of every shape once (evaluation mode: no dropout, nothing recorded).
    sd = calloc((size_t)ds.n, sizeof *sd);
    feat_data = calloc((size_t)ds.n, sizeof *feat_data);
    full_feat = calloc((size_t)ds.n, sizeof *full_feat);
    if (!sd || !feat_data || !full_feat) {
        free(used);
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    int P = cfg.model.out_features;
    for (int t = 0; t < n_used; t++) {
        int i = used[t];
        if (pipeline_shape_prepare(&sd[i], &ds, i, &cfg, &prov, NULL, &err)) {
            free(used);
            goto done;
        }
        if (adapt.steps == 0 &&
            pipeline_model_features(&feat_data[i], from_features ? &full_feat[i] : NULL, &model, &sd[i], &err)) {
            free(used);
            goto done;
        }
    }
    free(used);
    // The forward's arena (3.6 GB at 1M vertices) is not needed by the maps and the geodesic
    // tables below: give it back (the FM layer's small graphs allocate anew).
    if (adapt.steps == 0) graph_free(&model.g);

    // Maps and errors, grouped by target so each geodesic table is built once.
    po = calloc((size_t)n_pairs, sizeof *po);
    res = calloc((size_t)n_pairs, sizeof *res);
    if (!po || !res) {
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    for (int q = 0; q < n_pairs; q++) {
        po[q].src = pairs[2 * q];
        po[q].tgt = pairs[2 * q + 1];
        po[q].order = q;
    }
    qsort(po, (size_t)n_pairs, sizeof *po, cmp_by_tgt);
    if (root && staged_dir_begin(&stage, out_dir, &err)) goto done;
    // This rank's block of the sorted pairs (all of them in one process).
    int q_lo = (int)dist_block_lo(n_pairs, dist.size, dist.rank);
    int q_hi = (int)dist_block_lo(n_pairs, dist.size, dist.rank + 1);
    Progress prog;
    progress_init(&prog, stdout, "pairs", "pair", q_hi - q_lo, 0, 10, -1);
    int tab_for = -1;
    bool any_gt = false;
    for (int q = q_lo; q < q_hi; q++) {
        const ShapeData *x = &sd[po[q].src], *y = &sd[po[q].tgt];
        const Shape *sx = x->shape, *sy = y->shape;
        double t0 = dfm_now_ms();
        int *p2p = po[q].p2p = malloc(sizeof(int) * (size_t)sx->mesh.nv);  // freed with po
        if (!p2p) {
            dfm_error_set(&err, "out of memory");
            goto done;
        }
        real *fa = feat_data[po[q].src], *fb = feat_data[po[q].tgt], *aa = NULL, *ab = NULL;
        real *ffa = full_feat[po[q].src], *ffb = full_feat[po[q].tgt], *afa = NULL, *afb = NULL;
        double l0 = NAN, l1 = NAN;  // the adaptation's first and last loss
        if (adapt.steps > 0) {
            if (adapt_pair_features(&aa, &ab, from_features ? &afa : NULL, from_features ? &afb : NULL, &l0, &l1,
                                    &model, x, y, &adapt, &err))
                goto done;
            fa = aa, fb = ab, ffa = afa, ffb = afb;
        }
        int prc = pipeline_pair_pointmap(p2p, NULL, &model.g, x, y, fa, fb, ffa, ffb, P, &cfg, k0, k1, &err);
        free(aa);
        free(ab);
        free(afa);
        free(afb);
        if (prc) goto done;
        po[q].seconds = (dfm_now_ms() - t0) / 1000;
        po[q].err_x100 = po[q].sym_x100 = NAN;
        if (sx->gt && sy->gt) {
            if (tab_for != po[q].tgt) {
                fmap_geo_table_free(&tab);
                memset(&tab, 0, sizeof tab);
                // From the ground-truth vertices and, when there is one, the symmetric ones.
                int ns = sy->n_gt + (sy->sym ? sy->n_sym : 0);
                int *srcs = malloc(sizeof(int) * (size_t)ns);
                if (!srcs) {
                    dfm_error_set(&err, "out of memory");
                    goto done;
                }
                memcpy(srcs, sy->gt, sizeof(int) * (size_t)sy->n_gt);
                if (sy->sym) memcpy(srcs + sy->n_gt, sy->sym, sizeof(int) * (size_t)sy->n_sym);
                int trc = fmap_geo_table_build(&tab, &sy->mesh, srcs, ns, &err);
                free(srcs);
                if (trc) goto done;
                tab_for = po[q].tgt;
            }
            int n = sx->n_gt < sy->n_gt ? sx->n_gt : sy->n_gt;
            po[q].errors = malloc(sizeof(double) * (size_t)n);
            po[q].n_err = n;
            if (!po[q].errors ||
                fmap_eval_pair(po[q].errors, &po[q].err_x100, p2p, sx->mesh.nv, sx->gt, sy->gt, n, &tab, &err)) {
                if (!err.failed) dfm_error_set(&err, "out of memory");
                goto done;
            }
            // The same n points against the mirror images (dataset_load makes n_sym = n_gt).
            if (sy->sym && fmap_eval_pair(NULL, &po[q].sym_x100, p2p, sx->mesh.nv, sx->gt, sy->sym, n, &tab, &err))
                goto done;
        }
        char extra[300];
        if (adapt.steps > 0)
            snprintf(extra, sizeof extra, "%.100s -> %.100s: %.2f (adaptation loss %.4g -> %.4g)", sx->name, sy->name,
                     po[q].err_x100, l0, l1);
        else
            snprintf(extra, sizeof extra, "%.100s -> %.100s: %.2f", sx->name, sy->name, po[q].err_x100);
        progress_update(&prog, q - q_lo + 1, extra);
    }
    progress_finish(&prog, NULL);
    fmap_geo_table_free(&tab);
    memset(&tab, 0, sizeof tab);
    if (gather_pair_results(&dist, po, n_pairs, &ds, &err)) goto done;
    if (!root) {  // the outputs are rank 0's
        rc = 0;
        goto done;
    }
    for (int q = 0; q < n_pairs; q++) {
        const Shape *sx = &ds.shapes[po[q].src], *sy = &ds.shapes[po[q].tgt];
        if (sx->gt && sy->gt) any_gt = true;
        if (out_dir_arg && write_pair_outputs(stage.stage, sx, sy, po[q].p2p, &err)) goto done;
        if (po[q].order < n_render) {
            char png[4200 + 300];
            snprintf(png, sizeof png, "%s/%s__%s.png", stage.stage, sx->name, sy->name);
            if (viz_pair_image_write(png, &sx->mesh, &sy->mesh, po[q].p2p, sx->name, sy->name, &vopt, &err)) goto done;
        }
        free(po[q].p2p);
        po[q].p2p = NULL;
    }

    // Table in the pairs' original order is not needed: sorted by target reads fine.
    int n_res = 0;
    long n_points = 0;
    for (int q = 0; q < n_pairs; q++) {
        if (isnan(po[q].err_x100)) continue;
        snprintf(res[n_res].src, sizeof res[n_res].src, "%.63s", ds.shapes[po[q].src].name);
        snprintf(res[n_res].tgt, sizeof res[n_res].tgt, "%.63s", ds.shapes[po[q].tgt].name);
        res[n_res].err_x100 = po[q].err_x100;
        res[n_res].seconds = po[q].seconds;
        res[n_res].has_sym = !isnan(po[q].sym_x100);
        res[n_res].sym_x100 = po[q].sym_x100;
        n_points += po[q].n_err;
        n_res++;
    }
    char path[4200 + 64];
    if (!any_gt) {
        printf("no ground truth for these pairs: maps computed, no errors\n");
    } else {
        double *all = malloc(sizeof(double) * (size_t)(n_points > 0 ? n_points : 1));
        double th[PCK_POINTS], pck[PCK_POINTS];
        if (!all) {
            dfm_error_set(&err, "out of memory");
            goto done;
        }
        long o = 0;
        for (int q = 0; q < n_pairs; q++)
            if (po[q].errors) {
                memcpy(all + o, po[q].errors, sizeof(double) * (size_t)po[q].n_err);
                o += po[q].n_err;
            }
        fmap_pck_thresholds(th, PCK_POINTS, 0.25);
        fmap_pck(pck, all, n_points, th, PCK_POINTS);
        free(all);
        // Per-pair rows (a long list is summarised by the table below).
        if (n_res <= 40) {
            const char *hdr[3] = {"source", "target", "error x100"};
            const char **cells = malloc(sizeof(char *) * 3 * (size_t)n_res);
            char (*num)[32] = malloc(32 * (size_t)n_res);
            if (cells && num) {
                for (int r = 0; r < n_res; r++) {
                    snprintf(num[r], 32, "%.2f", res[r].err_x100);
                    cells[3 * r] = res[r].src;
                    cells[3 * r + 1] = res[r].tgt;
                    cells[3 * r + 2] = num[r];
                }
                printf("\n");
                table_print(stdout, 3, hdr, n_res, cells);
            }
            free(cells);
            free(num);
        }
        FmapEvalSummary sum;
        fmap_eval_summarize(&sum, res, n_res);
        char title[128];
        snprintf(title, sizeof title, "%s%s%s%s", ckpt, from_features ? ", map from features" : "",
                 adapt.steps > 0 ? " + adaptation" : "", k1 ? " + ZoomOut" : "");
        printf("\n");
        fmap_eval_print_table(stdout, title, &sum, th, pck, PCK_POINTS);
        snprintf(path, sizeof path, "%s/errors.csv", stage.stage);
        if (fmap_eval_write_pairs_csv(path, res, n_res, &err)) goto done;
        snprintf(path, sizeof path, "%s/pck.csv", stage.stage);
        if (fmap_eval_write_pck_csv(path, th, pck, PCK_POINTS, &err)) goto done;
        double thx[PCK_POINTS];
        for (int t = 0; t < PCK_POINTS; t++) thx[t] = th[t];
        PlotSeries s = {thx, pck, PCK_POINTS, k1 ? "with ZoomOut" : "network", {200, 40, 40}};
        PlotSpec spec = plot_spec_default();
        spec.title = "PCK: fraction of points within a geodesic error";
        spec.xlabel = "geodesic error / sqrt(area)";
        spec.ylabel = "fraction";
        spec.y_min = 0;
        spec.y_max = 1;
        snprintf(path, sizeof path, "%s/pck.png", stage.stage);
        if (png_plot_lines(path, &spec, &s, 1, &err)) goto done;
        printf("\nmean geodesic error (x100): %.3f over %d pairs\n", sum.mean_x100, n_res);
    }
    // All outputs are written: move them into out_dir (or, on failure, none).
    int n_written = 0;
    if (staged_dir_commit(&stage, &n_written, &err)) goto done;
    if (any_gt)
        printf("written: %s/errors.csv, %s/pck.csv, %s/pck.png%s\n", out_dir, out_dir, out_dir,
               out_dir_arg ? " and the maps and coloured PLY meshes" : "");
    else if (n_written && out_dir_arg)
        printf("written: the maps and coloured PLY meshes in %s\n", out_dir);
    if (n_render > 0)
        printf("pictures of the first %d pair(s): %s/<src>__<tgt>.png\n", n_render < n_pairs ? n_render : n_pairs,
               out_dir);
    rc = 0;
done:
    if (rc && dist.size > 1)
        fprintf(stderr, "dfm eval (rank %d of %d): %s%s\n", dist.rank, dist.size, err.msg,
                stage.stage[0] ? " (no output written)" : "");
    else if (rc)
        fprintf(stderr, "dfm eval: %s%s\n", err.msg, stage.stage[0] ? " (no output written)" : "");
    staged_dir_abort(&stage);
    fmap_geo_table_free(&tab);
    if (po)
        for (int q = 0; q < n_pairs; q++) {
            free(po[q].errors);
            free(po[q].p2p);
        }
    free(po);
    free(res);
    if (sd && ds_open)
        for (int i = 0; i < ds.n; i++)
            if (sd[i].shape) pipeline_shape_release(&sd[i], &prov);
    if (feat_data && ds_open)
        for (int i = 0; i < ds.n; i++) free(feat_data[i]);
    free(feat_data);
    if (full_feat && ds_open)
        for (int i = 0; i < ds.n; i++) free(full_feat[i]);
    free(full_feat);
    free(sd);
    free(pairs);
    pipeline_model_free(&model);
    if (ds_open) dataset_free(&ds, &prov);
    if (rc) dist_abort(&dist, 1);  // a failing rank stops all of them (after its message)
    dist_finalize(&dist);
    return rc;
}
