// The eval path's conventions end to end: for a demo pair (src, tgt) with descriptors
// that agree through the ground truth (smooth functions of each vertex's template
// parameter), the FM layer + point map src → tgt must have a small geodesic error, and
// ZoomOut must not break it; the same map with src and tgt swapped in the descriptors
// must be much worse (so a direction mix-up cannot pass); the same with the WTFM layer
// (fmap.layer: wtfm). And unsupervised training steps with the coupling term alone
// (loss.w_couple, coupling.h), and with the WTFM layer and the Sinkhorn term alone
// (loss.w_sinkhorn, sinkhorn_loss.h), lower it on a demo pair and repeat bit for bit from
// the same seeds. The step cache (inputs, ground-truth maps) gives the numbers of
// recomputing them.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>
#include <unistd.h>

#include "fmap/eval.h"
#include "fmap/pointmap.h"
#include "test_util.h"
#include "train/checkpoint.h"
#include "train/config.h"
#include "train/dataset.h"
#include "train/demo_data.h"
#include "train/fsutil.h"
#include "train/loss_terms.h"
#include "train/ops_provider.h"
#include "train/pairs_file.h"
#include "train/pipeline.h"
#include "train/progress.h"
#include "train/step_cache.h"

#define P 12

// Descriptors of a vertex with template parameter u: u, u², u_i u_j, sin(3 u)...
static void descr(const double *u, double *f) {
    f[0] = u[0], f[1] = u[1], f[2] = u[2];
    f[3] = u[0] * u[1], f[4] = u[1] * u[2], f[5] = u[0] * u[2];
    f[6] = u[0] * u[0] - u[1] * u[1], f[7] = 3 * u[2] * u[2] - 1;
    f[8] = sin(3 * u[0]), f[9] = sin(3 * u[1]), f[10] = sin(3 * u[2]), f[11] = u[0] * u[1] * u[2];
}

// A = Φ_kᵀ M F for the shape's template parameters.
static real *spectral_descr(const ShapeData *sd, const double *params) {
    int V = sd->ops.nv, k = sd->k;
    real *a = calloc((size_t)k * P, sizeof *a);
    for (int v = 0; v < V; v++) {
        double f[P];
        descr(params + 3 * v, f);
        for (int i = 0; i < k; i++)
            for (int c = 0; c < P; c++) a[i * P + c] += (real)(sd->evecs_mass_k[(size_t)v * k + i] * f[c]);
    }
    return a;
}

// Writes the 3-shape demo dataset (2 training shapes) into a fresh /tmp/dfm_pipe_<tag>_<pid>,
// its name in dir (capacity n). Returns the options it was generated with.
static DemoDataOptions demo3_write(char *dir, size_t n, const char *tag) {
    snprintf(dir, n, "/tmp/dfm_pipe_%s_%d", tag, (int)getpid());
    DemoDataOptions opt = demo_data_default_options();
    opt.n_shapes = 3;
    opt.n_train = 2;
    DfmError err = {0};
    if (demo_data_write(dir, &opt, &err)) fail_msg("%s", err.msg);
    return opt;
}

static void dir_remove(const char *dir) {
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

// Opens the demo dataset in dir and prepares shapes 0 (x) and 2 (y) under cfg.
static void open_demo_pair(Dataset *ds, OpsProviderCtx *pctx, OpsProvider *prov, ShapeData *x, ShapeData *y,
                           const char *dir, const char *cache, const DfmConfig *cfg) {
    DfmError err = {0};
    ops_provider_init(prov, pctx, cache);
    int which[2] = {0, 2};
    if (dataset_open(ds, dir, "train.txt", "test.txt", &err) || dataset_load(ds, which, 2, true, &err))
        fail_msg("%s", err.msg);
    if (pipeline_shape_prepare(x, ds, 0, cfg, prov, NULL, &err) || pipeline_shape_prepare(y, ds, 2, cfg, prov, NULL, &err))
        fail_msg("%s", err.msg);
}

// A pair of demo shapes prepared for the pipeline (shapes 0 and 2 of a 3-shape demo set, K = 40
// eigenpairs, fmap.k = 20, the default layer), their template parameters u (V, 3) regenerated
// from the same options, and spectral descriptors A, B (k, P) of those parameters.
typedef struct DemoPair {
    char dir[128], cache[160];
    DemoDataOptions opt;
    DfmConfig cfg;
    Dataset ds;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData x, y;
    Mesh mx, my;
    double *ux, *uy;  // (V, 3) template parameters
    int *gtmp;
    real *A, *B;      // (k, P)
    Graph g;
} DemoPair;

static void demo_pair_open(DemoPair *d, const char *tag) {
    d->opt = demo3_write(d->dir, sizeof d->dir, tag);
    snprintf(d->cache, sizeof d->cache, "%s/cache", d->dir);
    DfmError err = {0};
    config_defaults(&d->cfg);
    d->cfg.model.k_eig = 40;
    d->cfg.fmap.k = 20;
    open_demo_pair(&d->ds, &d->pctx, &d->prov, &d->x, &d->y, d->dir, d->cache, &d->cfg);
    d->gtmp = malloc(sizeof(int) * (size_t)d->opt.n_gt);
    assert_int_equal(demo_shape_generate(&d->opt, 0, &d->mx, d->gtmp, &d->ux, &err), 0);
    assert_int_equal(demo_shape_generate(&d->opt, 2, &d->my, d->gtmp, &d->uy, &err), 0);
    assert_int_equal(d->mx.nv, d->x.ops.nv);
    d->A = spectral_descr(&d->x, d->ux);
    d->B = spectral_descr(&d->y, d->uy);
    graph_init(&d->g, 0, 1);
    d->g.training = false;
}

static void demo_pair_close(DemoPair *d) {
    free(d->A), free(d->B), free(d->ux), free(d->uy), free(d->gtmp);
    mesh_free(&d->mx);
    mesh_free(&d->my);
    graph_free(&d->g);
    pipeline_shape_release(&d->x, &d->prov);
    pipeline_shape_release(&d->y, &d->prov);
    dataset_free(&d->ds, &d->prov);
    dir_remove(d->dir);
}

static void test_directions(void **state) {
    (void)state;
    DemoPair d;
    demo_pair_open(&d, "eval");
    DfmError err = {0};
    DfmConfig cfg = d.cfg;
    FmapGeoTable tab;
    if (fmap_geo_table_build(&tab, &d.y.shape->mesh, d.y.shape->gt, d.y.shape->n_gt, &err)) fail_msg("%s", err.msg);
    int *p2p = malloc(sizeof(int) * (size_t)d.x.ops.nv);
    double e_net, e_zoom, e_swapped, e_wtfm;
    int n = d.x.shape->n_gt;
    cfg.fmap.layer = CFG_LAYER_WTFM;  // (μ = 1e-3: P = 12 < k = 20)
    if (pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, d.B, NULL, NULL, P, &cfg, 0, 0, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_wtfm, p2p, d.x.ops.nv, d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    cfg.fmap.layer = CFG_LAYER_GEOMFMAPS;
    if (pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, d.B, NULL, NULL, P, &cfg, 0, 0, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_net, p2p, d.x.ops.nv, d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    if (pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, d.B, NULL, NULL, P, &cfg, 20, 40, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_zoom, p2p, d.x.ops.nv, d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    // Descriptors that do not agree: tgt's descriptors replaced by a mirrored template.
    for (int v = 0; v < d.my.nv; v++) d.uy[3 * v] = -d.uy[3 * v];
    real *Bm = spectral_descr(&d.y, d.uy);
    if (pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, Bm, NULL, NULL, P, &cfg, 0, 0, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_swapped, p2p, d.x.ops.nv, d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    // eval.pointmap: features, with the template parameters as the features (V, 3): the cosine
    // nearest neighbours of the unit rows (nearly the true map), then ZoomOut from its C.
    double e_feat, e_feat_zoom;
    real *Fx = malloc(sizeof(real) * 3 * (size_t)d.mx.nv), *Fy = malloc(sizeof(real) * 3 * (size_t)d.my.nv);
    for (int v = 0; v < 3 * d.mx.nv; v++) Fx[v] = (real)d.ux[v];
    for (int v = 0; v < 3 * d.my.nv; v++) Fy[v] = (real)(v % 3 == 0 ? -d.uy[v] : d.uy[v]);  // uy without the mirroring
    cfg.eval.pointmap = CFG_POINTMAP_FEATURES;
    assert_int_equal(pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, d.B, NULL, NULL, 3, &cfg, 0, 0, &err), -1);
    assert_non_null(strstr(err.msg, "features"));
    err = (DfmError){0};
    if (pipeline_pair_pointmap(p2p, NULL, &d.g, &d.x, &d.y, d.A, d.B, Fx, Fy, 3, &cfg, 0, 0, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_feat, p2p, d.x.ops.nv, d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    double *cz = malloc(sizeof(double) * 40 * 40);
    if (pipeline_pair_pointmap(p2p, cz, &d.g, &d.x, &d.y, d.A, d.B, Fx, Fy, 3, &cfg, 20, 40, &err))
        fail_msg("%s", err.msg);
    assert_int_equal(fmap_eval_pair(NULL, &e_feat_zoom, p2p, d.x.ops.nv,
                                    d.x.shape->gt, d.y.shape->gt, n, &tab, &err), 0);
    cfg.eval.pointmap = CFG_POINTMAP_FMAP;
    free(cz);
    free(Fx);
    free(Fy);
    print_message("error x100: consistent descriptors %.2f, + ZoomOut %.2f, mirrored descriptors %.2f, WTFM layer %.2f, "
                  "map from features %.2f, + ZoomOut %.2f\n", e_net, e_zoom, e_swapped, e_wtfm, e_feat, e_feat_zoom);
    assert_true(e_feat < e_net);
    assert_true(e_feat_zoom < 6);
    assert_true(e_net < 6);
    assert_true(e_wtfm < 6);
    assert_true(e_zoom < 6);
    assert_true(e_swapped > 2 * e_net);
    free(p2p);
    free(Bm);
    fmap_geo_table_free(&tab);
    demo_pair_close(&d);
}

// Runs `steps` coupling (+ a little orientation) training steps on demo shapes 0 → 2 of a small network; returns
// the coupling value of the first and last step and the last total.
static void coupling_steps(const char *dir, int steps, double *first, double *last, double *total) {
    char cache[160];
    snprintf(cache, sizeof cache, "%s/cache", dir);
    DfmConfig cfg;
    config_defaults(&cfg);
    cfg.model.k_eig = 40, cfg.model.width = 16, cfg.model.n_blocks = 1, cfg.model.mlp_hidden = 16;
    cfg.model.out_features = 16, cfg.model.dropout = 0;
    cfg.fmap.k = 20;
    cfg.loss.weight[LOSS_BIJ] = cfg.loss.weight[LOSS_ORTH] = cfg.loss.weight[LOSS_LAP] = cfg.loss.weight[LOSS_DESC] = 0;
    cfg.loss.weight[LOSS_COUPLE] = 1, cfg.loss.couple_samples = 300, cfg.loss.tau = 0.07;
    DfmError err = {0};
    Dataset ds;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData x, y;
    open_demo_pair(&ds, &pctx, &prov, &x, &y, dir, cache, &cfg);
    // The orientation term rides along at a small weight (it must run, be finite and repeat).
    cfg.loss.weight[LOSS_ORIENT] = 1e-6;
    double *ox, *oy;
    if (pipeline_orientation_operators(&ox, &x, cfg.loss.orient_wks, &err) ||
        pipeline_orientation_operators(&oy, &y, cfg.loss.orient_wks, &err))
        fail_msg("%s", err.msg);
    for (int f = 0; f < PIPELINE_N_ORIENT; f++)  // exactly antisymmetric, not zero
        for (int i = 0; i < cfg.fmap.k; i++) {
            assert_true(ox[(f * cfg.fmap.k + i) * cfg.fmap.k + i] == 0);
            for (int j = 0; j < cfg.fmap.k; j++)
                assert_true(ox[(f * cfg.fmap.k + i) * cfg.fmap.k + j] == -ox[(f * cfg.fmap.k + j) * cfg.fmap.k + i]);
        }
    double on = 0;
    for (int i = 0; i < PIPELINE_N_ORIENT * cfg.fmap.k * cfg.fmap.k; i++) on += fabs(ox[i]);
    assert_true(on > 1e-3);
    x.orient = ox, y.orient = oy, x.n_orient = y.n_orient = PIPELINE_N_ORIENT;
    DiffusionNet net;
    if (diffusion_net_init(&net, pipeline_net_config(&cfg), pipeline_input_channels(&cfg), 5, &err)) fail_msg("%s", err.msg);
    AdamConfig ac = adam_default_config();
    ac.lr = 1e-2;
    Adam opt;
    assert_int_equal(adam_init(&opt, &net.params, ac), 0);
    Graph g;
    graph_init(&g, 0, 7);
    Rng rng;
    rng_seed(&rng, 3);
    for (int s = 0; s < steps; s++) {
        PipelineStep r;
        if (pipeline_train_step(&g, &net, &opt, &cfg, &x, &y, NULL, &rng, &r, &err)) fail_msg("%s", err.msg);
        double couple = r.term[LOSS_COUPLE], orient = r.term[LOSS_ORIENT];
        assert_true(isfinite(couple) && couple > 0);
        assert_true(r.term[LOSS_BIJ] == 0 && r.term[LOSS_ORTH] == 0 && r.term[LOSS_DESC] == 0);
        assert_true(isfinite(orient) && orient > 0);
        assert_true(fabs(r.total - (couple + 1e-6 * orient)) <= 1e-5 * r.total);  // the weighted sum
        if (s == 0) *first = couple;
        *last = couple, *total = r.total;
    }
    // Without the operators the term is an error, not a silent zero.
    x.orient = NULL;
    PipelineStep r;
    assert_int_equal(pipeline_train_step(&g, &net, &opt, &cfg, &x, &y, NULL, &rng, &r, &err), -1);
    assert_non_null(strstr(err.msg, "orientation operators"));
    free(ox);
    free(oy);
    graph_free(&g);
    adam_free(&opt);
    diffusion_net_free(&net);
    pipeline_shape_release(&x, &prov);
    pipeline_shape_release(&y, &prov);
    dataset_free(&ds, &prov);
}

// How the point map's C is solved at inference (eval.fmap_mu, eval.fmap_symmetric): fmap_mu
// equal to fmap.mu changes nothing; another value gives the C of a model trained with that
// fmap.mu, bit for bit; symmetric gives the mean of C_y→x and the transpose of the swapped
// pair's C_x→y, and the map read off that mean.
static void test_fmap_solve_at_inference(void **state) {
    (void)state;
    DemoPair d;
    demo_pair_open(&d, "solve");
    DfmError err = {0};
    DfmConfig cfg = d.cfg;
    enum { K = 20 };
    ShapeData *x = &d.x, *y = &d.y;
    const real *A = d.A, *B = d.B;
    Graph *g = &d.g;
    int nx = x->ops.nv, ny = y->ops.nv;
    int *p0 = malloc(sizeof(int) * (size_t)nx), *p1 = malloc(sizeof(int) * (size_t)nx),
        *pc = malloc(sizeof(int) * (size_t)nx), *pswap = malloc(sizeof(int) * (size_t)ny);
    double c0[K * K], c1[K * K], cswap[K * K], csym[K * K];
    for (int layer = 0; layer < 2; layer++) {
        cfg.fmap.layer = layer ? CFG_LAYER_WTFM : CFG_LAYER_GEOMFMAPS;
        cfg.fmap.mu = 1e-3;
        cfg.eval.fmap_mu = -1;
        cfg.eval.fmap_symmetric = false;
        assert_int_equal(config_validate(&cfg, "t", &err), 0);
        if (pipeline_pair_pointmap(p0, c0, g, x, y, A, B, NULL, NULL, P, &cfg, 0, 0, &err)) fail_msg("%s", err.msg);
        cfg.eval.fmap_mu = 1e-3;  // = fmap.mu
        if (pipeline_pair_pointmap(p1, c1, g, x, y, A, B, NULL, NULL, P, &cfg, 0, 0, &err)) fail_msg("%s", err.msg);
        assert_memory_equal(c0, c1, sizeof c0);
        assert_memory_equal(p0, p1, sizeof(int) * (size_t)nx);
        cfg.eval.fmap_mu = 0.1;  // another weight: the C of fmap.mu = 0.1
        if (pipeline_pair_pointmap(p1, c1, g, x, y, A, B, NULL, NULL, P, &cfg, 0, 0, &err)) fail_msg("%s", err.msg);
        cfg.eval.fmap_mu = -1;
        cfg.fmap.mu = 0.1;
        if (pipeline_pair_pointmap(pc, csym, g, x, y, A, B, NULL, NULL, P, &cfg, 0, 0, &err)) fail_msg("%s", err.msg);
        assert_memory_equal(c1, csym, sizeof c1);
        double diff = 0;
        for (int e = 0; e < K * K; e++) diff = fmax(diff, fabs(c1[e] - c0[e]));
        assert_true(diff > 1e-4);
        cfg.fmap.mu = 1e-3;
        // Symmetric: the mean of C_y→x (c0) and the transpose of the swapped pair's C_x→y.
        if (pipeline_pair_pointmap(pswap, cswap, g, y, x, B, A, NULL, NULL, P, &cfg, 0, 0, &err))
            fail_msg("%s", err.msg);
        cfg.eval.fmap_symmetric = true;
        if (pipeline_pair_pointmap(p1, csym, g, x, y, A, B, NULL, NULL, P, &cfg, 0, 0, &err)) fail_msg("%s", err.msg);
        double dev = 0, asym = 0;
        for (int r = 0; r < K; r++)
            for (int c = 0; c < K; c++) {
                dev = fmax(dev, fabs(csym[r * K + c] - 0.5 * (c0[r * K + c] + cswap[c * K + r])));
                asym = fmax(asym, fabs(c0[r * K + c] - cswap[c * K + r]));
            }
        print_message("layer %s: max |C_sym - mean| = %.3g, max |C_yx - C_xy^T| = %.3g, C(mu 0.1) - C = %.3g\n",
                      layer ? "wtfm" : "geomfmaps", dev, asym, diff);
        assert_true(dev <= 1e-6);
        assert_true(asym > 1e-6);  // the two directions differ, so the mean is a new map
        FmapBasis bx = pipeline_basis(x), by = pipeline_basis(y);
        if (fmap_pointmap_from_C(pc, csym, K, K, &by, &bx, &err)) fail_msg("%s", err.msg);
        assert_memory_equal(p1, pc, sizeof(int) * (size_t)nx);
        cfg.eval.fmap_symmetric = false;
    }
    // The config refuses a negative weight other than -1.
    cfg.eval.fmap_mu = -0.5;
    assert_int_equal(config_validate(&cfg, "t", &err), -1);
    assert_non_null(strstr(err.msg, "eval.fmap_mu"));
    free(p0), free(p1), free(pc), free(pswap);
    demo_pair_close(&d);
}

static void test_coupling_training(void **state) {
    (void)state;
    char dir[128];
    demo3_write(dir, sizeof dir, "couple");
    int steps = getenv("DFM_SANITIZER") ? 15 : 60;
    double f1, l1, t1, f2, l2, t2;
    coupling_steps(dir, steps, &f1, &l1, &t1);
    coupling_steps(dir, steps, &f2, &l2, &t2);
    print_message("coupling (+ 1e-6 orientation) training, %d steps: coupling %.4g -> %.4g\n", steps, f1, l1);
    assert_true(l1 < 0.9 * f1);  // a wrong gradient sign would raise it
    assert_true(f1 == f2 && l1 == l2 && t1 == t2);  // same seeds, same numbers
    dir_remove(dir);
}

// Supervised steps (WKS input, C_gt both ways) on demo shapes 0 <-> 2, alternating directions,
// with the shapes prepared afresh every step as dfm train does for large datasets, through a
// StepCache or none. Outputs: the final weights (n_out values) and the loss of each step.
static void supervised_steps(const char *dir, bool use_cache, int steps, real *w_out, size_t n_out, double *losses) {
    char cache_dir[160];
    snprintf(cache_dir, sizeof cache_dir, "%s/cache", dir);
    DfmConfig cfg;
    config_defaults(&cfg);
    cfg.model.k_eig = 40, cfg.model.width = 16, cfg.model.n_blocks = 1, cfg.model.mlp_hidden = 16;
    cfg.model.out_features = 16, cfg.model.dropout = 0.3, cfg.model.input = CFG_INPUT_WKS, cfg.model.n_descr = 24;
    cfg.fmap.k = 20;
    cfg.loss.type = CFG_LOSS_SUPERVISED;
    DfmError err = {0};
    Dataset ds;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData x, y;
    open_demo_pair(&ds, &pctx, &prov, &x, &y, dir, cache_dir, &cfg);
    pipeline_shape_release(&x, &prov);
    pipeline_shape_release(&y, &prov);
    StepCache cache;
    if (step_cache_init(&cache, ds.n, &err)) fail_msg("%s", err.msg);
    DiffusionNet net;
    if (diffusion_net_init(&net, pipeline_net_config(&cfg), pipeline_input_channels(&cfg), 5, &err)) fail_msg("%s", err.msg);
    Adam opt;
    assert_int_equal(adam_init(&opt, &net.params, adam_default_config()), 0);
    Graph g;
    graph_init(&g, 0, 7);
    Rng rng;
    rng_seed(&rng, 3);
    for (int s = 0; s < steps; s++) {
        int a = s % 2 ? 2 : 0, b = 2 - a;
        StepCache *c = use_cache ? &cache : NULL;
        if (pipeline_shape_prepare(&x, &ds, a, &cfg, &prov, c, &err) ||
            pipeline_shape_prepare(&y, &ds, b, &cfg, &prov, c, &err))
            fail_msg("%s", err.msg);
        assert_true(x.input_owned == !use_cache);
        PipelineStep r;
        if (pipeline_train_step(&g, &net, &opt, &cfg, &x, &y, c, &rng, &r, &err)) fail_msg("%s", err.msg);
        losses[s] = r.total;
        pipeline_shape_release(&x, &prov);
        pipeline_shape_release(&y, &prov);
    }
    if (use_cache) {  // filled: both shapes' inputs, both directions' maps
        assert_non_null(cache.input[0]);
        assert_non_null(cache.gt_map[0 * ds.n + 2]);
        assert_non_null(cache.gt_map[2 * ds.n + 0]);
    }
    size_t o = 0;
    for (int i = 0; i < net.params.n && o < n_out; i++)
        for (size_t e = 0; e < tensor_numel(net.params.items[i]) && o < n_out; e++) w_out[o++] = net.params.items[i]->data[e];
    graph_free(&g);
    adam_free(&opt);
    diffusion_net_free(&net);
    step_cache_free(&cache);
    dataset_free(&ds, &prov);
}

// The step cache changes nothing: the same losses and weights, bit for bit, as recomputing
// the inputs and ground-truth maps at every step.
static void test_step_cache_exact(void **state) {
    (void)state;
    char dir[128];
    demo3_write(dir, sizeof dir, "cache");
    enum { STEPS = 6, NW = 4000 };
    static real wa[NW], wb[NW];
    double la[STEPS], lb[STEPS];
    supervised_steps(dir, false, STEPS, wa, NW, la);
    supervised_steps(dir, true, STEPS, wb, NW, lb);
    print_message("supervised loss %.6g -> %.6g over %d steps, with and without the cache\n", la[0], la[STEPS - 1], STEPS);
    assert_memory_equal(la, lb, sizeof la);
    assert_memory_equal(wa, wb, sizeof wa);
    assert_true(la[STEPS - 1] != la[0]);  // it trained
    dir_remove(dir);
}

// Steps of the paper's setup on demo shapes 0 → 2 with a small network: the WTFM layer (5
// scales, μ = 0, P ≥ k) and the Sinkhorn term alone; returns the Sinkhorn value of the first
// and last step.
static void sinkhorn_steps(const char *dir, int steps, int sampling, double lr, double *first, double *last,
                           double *head, double *tail) {
    char cache[160];
    snprintf(cache, sizeof cache, "%s/cache", dir);
    DfmConfig cfg;
    config_defaults(&cfg);
    // μ = 0 needs A Aᵀ definite: WKS input (xyz makes the first features rank 4), widths ≥ k,
    // and k = 12 (the network's smooth features on these small shapes have singular values
    // 1.7 ... 5e-6 at k = 20: A Aᵀ numerically singular after a few steps).
    cfg.model.k_eig = 40, cfg.model.width = 32, cfg.model.n_blocks = 1, cfg.model.mlp_hidden = 32;
    cfg.model.out_features = 32, cfg.model.dropout = 0;
    cfg.model.input = CFG_INPUT_WKS, cfg.model.n_descr = 32, cfg.train.augment = false;
    cfg.fmap.k = 12, cfg.fmap.mu = 0, cfg.fmap.layer = CFG_LAYER_WTFM;
    cfg.loss.weight[LOSS_BIJ] = cfg.loss.weight[LOSS_ORTH] = cfg.loss.weight[LOSS_LAP] = cfg.loss.weight[LOSS_DESC] = 0;
    cfg.loss.weight[LOSS_SINKHORN] = 1, cfg.loss.sinkhorn_samples = 200;
    cfg.loss.sinkhorn_sampling = sampling;
    DfmError err = {0};
    Dataset ds;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData x, y;
    open_demo_pair(&ds, &pctx, &prov, &x, &y, dir, cache, &cfg);
    DiffusionNet net;
    if (diffusion_net_init(&net, pipeline_net_config(&cfg), pipeline_input_channels(&cfg), 5, &err)) fail_msg("%s", err.msg);
    AdamConfig ac = adam_default_config();
    ac.lr = lr;
    Adam opt;
    assert_int_equal(adam_init(&opt, &net.params, ac), 0);
    Graph g;
    graph_init(&g, 0, 7);
    Rng rng;
    rng_seed(&rng, 3);
    for (int s = 0; s < steps; s++) {
        PipelineStep r;
        if (pipeline_train_step(&g, &net, &opt, &cfg, &x, &y, NULL, &rng, &r, &err)) fail_msg("%s", err.msg);
        double sk = r.term[LOSS_SINKHORN];
        assert_true(isfinite(sk) && sk > 0);
        assert_true(r.term[LOSS_BIJ] == 0 && r.term[LOSS_COUPLE] == 0 && r.term[LOSS_ORIENT] == 0);
        assert_true(r.total == sk);
        if (s == 0) *first = sk;
        *last = sk;
        // The means of the first and the last tenth of the steps (at least one step each).
        int m = steps / 10 > 0 ? steps / 10 : 1;
        if (s == 0) *head = *tail = 0;
        if (s < m) *head += sk / m;
        if (s >= steps - m) *tail += sk / m;
    }
    graph_free(&g);
    adam_free(&opt);
    diffusion_net_free(&net);
    pipeline_shape_release(&x, &prov);
    pipeline_shape_release(&y, &prov);
    dataset_free(&ds, &prov);
}

static void test_sinkhorn_training(void **state) {
    (void)state;
    char dir[128];
    demo3_write(dir, sizeof dir, "sinkhorn");
    int steps = getenv("DFM_SANITIZER") ? 15 : 60;
    double f1, l1, f2, l2, h, t;
    sinkhorn_steps(dir, steps, CFG_SAMPLING_VERTEX, 1e-2, &f1, &l1, &h, &t);
    sinkhorn_steps(dir, steps, CFG_SAMPLING_VERTEX, 1e-2, &f2, &l2, &h, &t);
    print_message("WTFM layer + Sinkhorn training, %d steps: sinkhorn %.4g -> %.4g\n", steps, f1, l1);
    assert_true(l1 < 0.9 * f1);
    assert_true(f1 == f2 && l1 == l2);
    // The same with the samples drawn by vertex area (the demo shapes' vertex areas differ 40-fold):
    // other samples, so another first value, repeated bit for bit. Drawn with replacement, the
    // samples cover less and one step's value is noisier (32 -> 35, 22, 24, ... 45 ... 12.5 over
    // 60 steps at 3e-3; at the 1e-2 above this small network's loss climbs again after 45 steps), so
    // the descent is judged on the means of the first and the last six steps, in the 60-step run.
    double fa1, la1, fa2, la2, ha, ta;
    sinkhorn_steps(dir, steps, CFG_SAMPLING_AREA, 3e-3, &fa1, &la1, &ha, &ta);
    sinkhorn_steps(dir, steps, CFG_SAMPLING_AREA, 3e-3, &fa2, &la2, &h, &t);
    print_message("the same, samples by area: sinkhorn %.4g -> %.4g (means of the first and last tenth %.4g -> %.4g)\n",
                  fa1, la1, ha, ta);
    assert_true(fa1 == fa2 && la1 == la2 && ha == h && ta == t);
    assert_true(fa1 != f1);
    if (!getenv("DFM_SANITIZER")) assert_true(ta < 0.8 * ha);
    dir_remove(dir);
}

// loss.orient_wks: first_k must give the operators of a shape whose basis holds exactly the
// first fmap.k eigenpairs (its rows copied out, so nothing else can be read), and `strided`
// (the old reading of model.k_eig-long rows with a stride of fmap.k) must differ from it,
// and equal it when model.k_eig = fmap.k.
static void test_orientation_rows(void **state) {
    (void)state;
    char dir[128], cache[160];
    demo3_write(dir, sizeof dir, "orient");
    snprintf(cache, sizeof cache, "%s/cache", dir);
    DfmError err = {0};
    DfmConfig cfg;
    config_defaults(&cfg);
    assert_int_equal(cfg.loss.orient_wks, CFG_ORIENT_WKS_FIRST_K);
    cfg.model.k_eig = 40, cfg.fmap.k = 20;
    Dataset ds;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData x, y;
    open_demo_pair(&ds, &pctx, &prov, &x, &y, dir, cache, &cfg);
    int V = x.ops.nv, K = x.ops.k, k = x.k, n = PIPELINE_N_ORIENT * k * k;
    assert_int_equal(K, 40);
    assert_int_equal(k, 20);
    ShapeData xk = x;  // the same shape with only the first k eigenvectors (borrowed, never released)
    double *evk = malloc(sizeof(double) * (size_t)V * k);
    for (int v = 0; v < V; v++) memcpy(evk + (size_t)v * k, x.ops.evecs + (size_t)v * K, sizeof(double) * k);
    xk.ops.evecs = evk, xk.ops.k = k;
    double *first = NULL, *ref = NULL, *ref_strided = NULL, *strided = NULL;
    if (pipeline_orientation_operators(&first, &x, CFG_ORIENT_WKS_FIRST_K, &err) ||
        pipeline_orientation_operators(&ref, &xk, CFG_ORIENT_WKS_FIRST_K, &err) ||
        pipeline_orientation_operators(&ref_strided, &xk, CFG_ORIENT_WKS_STRIDED, &err) ||
        pipeline_orientation_operators(&strided, &x, CFG_ORIENT_WKS_STRIDED, &err))
        fail_msg("%s", err.msg);
    double d_ref = 0, d_strided = 0, norm = 0;
    for (int i = 0; i < n; i++) {
        d_ref = fmax(d_ref, fabs(first[i] - ref[i]));
        d_strided = fmax(d_strided, fabs(first[i] - strided[i]));
        norm = fmax(norm, fabs(ref[i]));
        assert_true(ref[i] == ref_strided[i]);  // k_eig = fmap.k: the two readings agree
    }
    print_message("orientation operators: first_k vs a k-column basis %.3g, vs strided %.3g (max entry %.3g)\n", d_ref,
                  d_strided, norm);
    assert_true(norm > 1e-3);
    assert_true(d_ref <= 1e-12 * norm);
    assert_true(d_strided > 1e-2 * norm);
    free(first), free(ref), free(ref_strided), free(strided), free(evk);
    pipeline_shape_release(&x, &prov);
    pipeline_shape_release(&y, &prov);
    dataset_free(&ds, &prov);
    dir_remove(dir);
}

int main(void) {
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_directions), cmocka_unit_test(test_fmap_solve_at_inference),
                                       cmocka_unit_test(test_coupling_training),
                                       cmocka_unit_test(test_step_cache_exact), cmocka_unit_test(test_sinkhorn_training),
                                       cmocka_unit_test(test_orientation_rows)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
