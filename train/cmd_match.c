// dfm match SRC TGT [--model CKPT] [--k K] [--zoomout K0:K1] [--step S] [--samples N] [--orient W]
//           [--cache DIR] [--no-cache] [--gt SRC_VTS TGT_VTS] [--fmap-out C] [--render PNG [--render-up AXIS] [--render-front SIDE] [--render-width W]]
//           -v --out MAP
//
// Two methods, one output. Without --model, the classic axiomatic pipeline
// (src/fmap/axiomatic.h): WKS descriptors → functional map with descriptor preservation,
// Laplacian and descriptor commutativity (and, with --orient, orientation preservation) →
// point map → optional ZoomOut, or (--method mwp) that point map refined by multiscale
// spectral manifold wavelet preservation (src/fmap/mwp.h) instead of ZoomOut. With --model,
// the learned pipeline of dfm eval, through the
// same functions (train/pipeline.h): operators from the op cache → input features →
// DiffusionNet → FM layer → point map → optional ZoomOut; for a pair of a dataset it writes
// the bytes dfm eval --out writes for it.
// MAP gets one line per SRC vertex: the matched TGT vertex, 0-based; it is written to a
// unique MAP.tmp.XXXXXX and renamed. When SRC and TGT are the same file (or the same mesh in two
// files) its operators are built once. Both methods take each mesh's eigenbasis from the
// operator cache (geom/op_cache.h, the one dfm precompute fills; axiomatic: K = max(K, K1)) or
// build and store it there. --render PNG draws the map (viz/pair_image.h). --fmap-out C writes the final
// functional map, TGT → SRC as functions go (fmap/fmap_file.h: it carries values from TGT to SRC).
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/eval.h"
#include "fmap/mwp.h"
#include "fmap/fmap_file.h"
#include "fmap/zoomout_range.h"
#include "geom/op_cache.h"
#include "geom/vts_io.h"
#include "train/cli_args.h"
#include "train/cli_callbacks.h"
#include "train/commands.h"
#include "train/match.h"
#include "viz/pair_image.h"

static int write_map(const char *path, const int *map, int n, DfmError *err) {
    AtomicFile af;
    if (atomic_file_open(&af, path, "w", err)) return -1;
    for (int i = 0; i < n; i++) fprintf(af.f, "%d\n", map[i]);
    return atomic_file_commit(&af, err);  // reports any failed fprintf (the stream's error flag)
}

// "dir/name.off" → "name".
static void file_stem(char *buf, size_t n, const char *path) {
    const char *base = strrchr(path, '/');
    snprintf(buf, n, "%s", base ? base + 1 : path);
    char *dot = strrchr(buf, '.');
    if (dot && dot != buf) *dot = '\0';
}

// Both paths name one file (same device and inode).
static bool same_file(const char *a, const char *b) {
    struct stat sa, sb;
    return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// The mean geodesic error of the map against ground-truth files; printed on stdout.
static int check_gt(const Matched *m, const char *gt_src, const char *gt_tgt, DfmError *err) {
    int *gs = NULL, *gtg = NULL, ns = 0, nt = 0;
    FmapGeoTable tab = {0};
    double e = 0;
    int bad = vts_read(gt_src, m->src->nv, &gs, &ns, err) || vts_read(gt_tgt, m->tgt->nv, &gtg, &nt, err);
    if (!bad && ns != nt)
        bad = dfm_error_set(err, "%s has %d lines but %s has %d: they must list the same points", gt_src, ns, gt_tgt,
                            nt);
    if (!bad)
        bad = fmap_geo_table_build(&tab, m->tgt, gtg, nt, err) ||
              fmap_eval_pair(NULL, &e, m->map, m->src->nv, gs, gtg, ns, &tab, err);
    fmap_geo_table_free(&tab);
    free(gs), free(gtg);
    if (bad) return -1;
    printf("mean geodesic error x100: %.4f (%d ground-truth points)\n", e, ns);
    return 0;
}

static int choose_method(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    if (strcmp(value, "mwp") && strcmp(value, "fm")) return -1;
    *(bool *)o->target = !strcmp(value, "mwp");
    return 0;
}

int cmd_match(int argc, char **argv) {
    MatchArgs a = match_args_defaults();
    const char *out = NULL, *gt[2] = {NULL, NULL}, *render = NULL, *fmap_out = NULL;
    CliKRange zr = {0};
    VizPairImageOptions vopt = viz_pair_image_defaults();
    bool *ax = &a.axiomatic_opt;  // the options of the axiomatic method only
    const CliOption options[] = {
        {"out", 0, CLI_STRING, &out, "MAP", "output: one line per SRC vertex, the matched TGT vertex (0-based)",
         .what = "a path"},
        {"model", 0, CLI_STRING, &a.model, "CKPT",
         "a checkpoint of dfm train (e.g. checkpoints/faust_r_unsupervised.safetensors);\n"
         "the meshes need more vertices than its model.k_eig",
         .what = "a checkpoint file (.safetensors)"},
        {"pointmap", 0, CLI_CALL, &a.pointmap, "FROM",
         "with --model, FROM fmap or features: the point map from the functional map or\n"
         "from the features (cosine nearest neighbours); default the checkpoint's eval.pointmap",
         .call = cli_pointmap_option, .what = "fmap or features"},
        {"fmap-k", 0, CLI_INT, &a.fmap_k, "K",
         "with --model: solve the model's functional map at K x K from the same features\n"
         "(2 <= K <= model.k_eig; default the checkpoint's eval.fmap_k, else its fmap.k)",
         .lo = 2, .hi = 1024, .what = "a map size in [2, 1024]"},
        {"fmap-mu", 0, CLI_REAL, &a.fmap_mu, "MU",
         "with --model: solve the functional map the point map is read from with the\n"
         "regularisation weight MU (default: the checkpoint's eval.fmap_mu, else its fmap.mu;\n"
         "--adapt keeps fmap.mu)",
         .lo = 0, .hi = 1e6, .what = "a weight in [0, 1e6]"},
        {"fmap-symmetric", 0, CLI_CALL, &a.fmap_symmetric, "ON|OFF",
         "with --model, on: the point map's C_tgt->src is the mean of the layer's C_tgt->src and the\n"
         "transpose of its C_src->tgt (default: the checkpoint's eval.fmap_symmetric)",
         .call = cli_on_off_option, .what = "on or off"},
        {"adapt", 0, CLI_INT, &a.adapt.steps, "N",
         "with --model: fine-tune a copy of the network on this pair for N steps of the\n"
         "model's unsupervised loss first (test-time adaptation; same map as dfm eval --adapt N)",
         .lo = 0, .hi = 100000, .what = "a number of steps in [0, 100000]"},
        {"adapt-lr", 0, CLI_REAL, &a.adapt.lr, "LR", "its constant learning rate (default: the checkpoint's optim.lr)",
         .lo = 0, .hi = 1, .open = true, .what = "a learning rate in (0, 1)"},
        {"adapt-set", 0, CLI_CALL, &a.adapt, "KEY=VALUE", ADAPT_SET_HELP, .call = adapt_set_option,
         .what = "loss.KEY=VALUE"},
        {"zoomout", 0, CLI_KRANGE, &zr, "K0:K1",
         "refine with ZoomOut from K0 to K1 eigenpairs, 2 <= K0 <= K1 <= 1024.\n"
         "--model: K0 <= fmap.k, K1 <= model.k_eig, step 1 as in dfm eval; default the\n"
         "checkpoint's eval.zoomout, 'none' for no ZoomOut",
         .what = FMAP_ZOOMOUT_RANGE_RULE " or none"},
        {"cache", 0, CLI_STRING, &a.cache_dir, "DIR",
         "operator cache directory: each mesh's eigenbasis is loaded from it, or built and\n"
         "stored (axiomatic: K = max(K, K1) eigenpairs, so 'dfm precompute MESH --k K' fills\n"
         "it ahead). Default: --model the checkpoint's data.cache_dir, else $DFM_CACHE,\n"
         "$XDG_CACHE_HOME/dfm, ~/.cache/dfm",
         .what = "a directory"},
        {"no-cache", 0, CLI_FLAG, &a.no_cache, NULL, "neither read nor write the operator cache", .what = NULL},
        {"gt", 0, CLI_PAIR, gt, "SRC_VTS TGT_VTS",
         "also evaluate the map against ground-truth correspondences (.vts, line i of both\n"
         "naming matching vertices) and print the mean geodesic error x100 (heat-method\n"
         "geodesics on TGT, divided by sqrt(area))",
         .what = "two .vts files, SRC_VTS TGT_VTS"},
        {"render", 0, CLI_STRING, &render, "PNG",
         "also draw the map: source and target side by side, each from the front and the\n"
         "back, the source coloured by its normalised coordinates as RGB, the target by the\n"
         "same colours carried through the map",
         .what = "a .png path"},
        {"render-up", 0, CLI_CALL, &vopt, "AXIS", VIZ_RENDER_UP_HELP, .call = cli_render_option,
         .what = VIZ_RENDER_UP_VALUES},
        {"render-front", 0, CLI_CALL, &vopt, "SIDE", VIZ_RENDER_FRONT_HELP, .call = cli_render_option,
         .what = VIZ_RENDER_FRONT_VALUES},
        {"render-width", 0, CLI_INT, &vopt.width, "W", VIZ_RENDER_WIDTH_HELP, .lo = 800, .hi = 8000,
         .what = "a width in pixels, 800..8000"},
        {"fmap-out", 0, CLI_STRING, &fmap_out, "C",
         "also write the functional map: C takes spectral coefficients on TGT to those on\n"
         "SRC (the direction values go with this point map: dfm transfer TGT SRC --fmap C),\n"
         "with the two bases' sizes and keys. --model: the FM layer's (ZoomOut's with\n"
         "--zoomout); axiomatic: the one of the final point map, Phi_SRC^+ Phi_TGT[MAP]",
         .what = "a path"},
        {"verbose", 'v', CLI_FLAG, &a.verbose, NULL, "print timings", .what = NULL},
        {"k", 0, CLI_INT, &a.k, "K", "axiomatic: size of the functional map (default 35; with --zoomout, K0)",
         .lo = 2, .hi = 300, .given = ax},
        {"step", 0, CLI_INT, &a.step, "S", "axiomatic: ZoomOut growth per iteration (default 5)", .lo = 1, .hi = 300,
         .given = ax},
        {"samples", 0, CLI_INT, &a.n_samples, "N",
         "axiomatic: run the ZoomOut iterations on N random SRC vertices (K1 < N; default\n"
         "0 = all; N >= the vertex count of SRC means all)",
         .lo = 0, .hi = 1 << 30, .given = ax},
        {"orient", 0, CLI_REAL, &a.w_orient, "W",
         "axiomatic: weight of the orientation-preserving term, relative to the others\n"
         "(default 1; 0 = the classic energy without it)",
         .lo = 0, .hi = 1e12, .given = ax},
        {"method", 0, CLI_CALL, &a.mwp, "M",
         "axiomatic: fm (default) as above; mwp: the point map of the functional map\n"
         "refined by multiscale spectral manifold wavelet preservation (Hu et al. 2021) at a\n"
         "fixed size instead of ZoomOut (not combined with --zoomout)",
         .call = choose_method, .what = "fm or mwp", .given = ax},
        {"mwp-k", 0, CLI_INT, &a.mwp_params.k, "K", "axiomatic: size of the MWP maps (default 100)", .lo = 2,
         .hi = 300, .given = ax},
        {"mwp-scales", 0, CLI_INT, &a.mwp_params.n_scales, "N", "axiomatic: Meyer wavelet scales (default 5)",
         .lo = 1, .hi = 32, .given = ax},
        {"mwp-iters", 0, CLI_INT, &a.mwp_params.iters, "N",
         "axiomatic: at most N map updates (default 10; stops when the map is stable)", .lo = 1, .hi = 1000,
         .given = ax},
    };
    const CliCommand cmd = {
        .name = "match",
        .synopsis = "SRC TGT [--model CKPT [--pointmap FROM] [--fmap-k K] [--fmap-mu MU] [--fmap-symmetric ON|OFF] [--adapt N [--adapt-lr LR] [--adapt-set loss.KEY=VALUE]]] [--zoomout K0:K1] [--k K] [--step S] [--samples N]\n"
                    "                 [--orient W] [--cache DIR] [--no-cache] [--gt SRC_VTS TGT_VTS] [--fmap-out C]\n"
                    "                 [--render PNG [--render-up AXIS] [--render-front SIDE] [--render-width W]]\n"
                    "                 [-v] --out MAP",
        .about = "Matches two meshes. Without --model, axiomatic matching: WKS descriptors -> functional map\n"
                 "(descriptor preservation, Laplacian and descriptor commutativity, orientation) -> point map\n"
                 "-> optional ZoomOut. With --model, the learned pipeline of dfm eval: operators (from the\n"
                 "operator cache) -> input features -> DiffusionNet -> FM layer -> point map -> optional ZoomOut.\n"
                 "SRC, TGT: meshes (.off, .obj, .ply); both are normalised to unit area. The same file twice\n"
                 "is read and precomputed once. The options marked axiomatic are not combined with --model.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = 2,
        .pos_names = "SRC TGT",
    };
    const char *pos[2];
    int npos, prc = cli_parse(&cmd, argc, argv, pos, &npos);
    if (prc != CLI_CONTINUE) return prc;
    if (npos != 2 || !out) return cli_usage_error(&cmd, "%s", npos != 2 ? "need SRC and TGT meshes" : "--out MAP is required");
    if (zr.given) {
        a.zoom_none = zr.none;
        a.k0 = zr.none ? -1 : zr.k0;
        a.k1 = zr.none ? -1 : zr.k1;
    }
    const char *gt_src = gt[0], *gt_tgt = gt[1];
    a.src = pos[0];
    a.tgt = pos[1];
    if (!a.model && (a.adapt.steps > 0 || a.adapt.lr > 0 || a.adapt.n_loss_set > 0 || a.pointmap >= 0 || a.fmap_k > 0 ||
                     a.fmap_mu >= 0 || a.fmap_symmetric >= 0)) {
        fprintf(stderr, "dfm match: --adapt, --adapt-lr, --adapt-set, --pointmap, --fmap-k, --fmap-mu and --fmap-symmetric are options of a trained network: they go with "
                        "--model CKPT\n");
        return 2;
    }
    if (a.model && a.axiomatic_opt) {
        fprintf(stderr, "dfm match: --k, --step, --samples, --orient, --method and --mwp-* are options of the axiomatic "
                        "method; with --model the map size is the model's fmap.k and ZoomOut grows by 1\n");
        return 2;
    }
    if (a.mwp && a.k1 > 0) {
        fprintf(stderr, "dfm match: --method mwp refines the point map itself; it is not combined with --zoomout\n");
        return 2;
    }
    if (a.n_samples > 0 && a.k1 <= 0) {
        fprintf(stderr, "dfm match: --samples %d applies to the ZoomOut iterations; add --zoomout K0:K1 (or drop "
                        "--samples)\n", a.n_samples);
        return 2;
    }
    if (a.n_samples > 0 && a.n_samples <= a.k1) {
        fprintf(stderr, "dfm match: --samples %d is too few for ZoomOut up to K1 = %d: fitting a %d x %d map needs more "
                        "than %d sampled vertices (use --samples N with N > %d, or 0 for all vertices)\n",
                a.n_samples, a.k1, a.k1, a.k1, a.k1, a.k1);
        return 2;
    }
    if (!a.model && a.k0 > 0 && a.k > 0 && a.k != a.k0) {
        fprintf(stderr, "dfm match: --k %d and --zoomout %d:%d disagree: ZoomOut starts from the fitted map (K0 = K)\n",
                a.k, a.k0, a.k1);
        return 2;
    }
    // Fail before the work if an output cannot be written (the probe is a unique temporary file).
    const char *outputs[3] = {out, render, fmap_out};
    for (int o = 0; o < 3; o++) {
        AtomicFile probe;
        DfmError perr = {0};
        if (outputs[o] && atomic_file_open(&probe, outputs[o], "w", &perr)) {
            fprintf(stderr, "dfm match: cannot write the output: %s\n", perr.msg);
            return 1;
        }
        atomic_file_abort(&probe);
    }
    a.one_file = same_file(a.src, a.tgt);
    a.want_fmap = fmap_out != NULL;

    DfmError err = {0};
    Matched m;
    memset(&m, 0, sizeof m);
    int rc = match_run(&m, &a, &err);
    if (!rc && gt_src && check_gt(&m, gt_src, gt_tgt, &err)) rc = 1;
    if (!rc && write_map(out, m.map, m.src->nv, &err)) rc = 1;
    if (!rc && fmap_out) {
        FmapFile f = {.from = {m.tgt->nv, m.k_eig, op_cache_key(m.tgt, m.k_eig, 1)},
                      .to = {m.src->nv, m.k_eig, op_cache_key(m.src, m.k_eig, 1)},
                      .rows = m.kc,
                      .cols = m.kc,
                      .c = m.c};
        char note[8192];
        snprintf(note, sizeof note,
                 "written by dfm match %.2000s %.2000s%s%.2000s: FROM = %.2000s, TO = %.2000s\n"
                 "it carries values from FROM to TO: dfm transfer FROM TO --fmap THIS",
                 a.src, a.tgt, a.model ? " --model " : "", a.model ? a.model : "", a.tgt, a.src);
        if (fmap_file_write(fmap_out, &f, note, &err)) rc = 1;
    }
    if (!rc && render) {
        char sn[256], tn[256];
        file_stem(sn, sizeof sn, a.src);
        file_stem(tn, sizeof tn, a.tgt);
        if (viz_pair_image_write(render, m.src, m.tgt, m.map, sn, tn, &vopt, &err)) rc = 1;
    }
    if (rc) fprintf(stderr, "dfm match: %s\n", err.msg);
    matched_free(&m);
    return rc;
}
