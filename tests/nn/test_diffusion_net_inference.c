// DiffusionNet's inference forward (diffusion_net.h: g->record false gives each block's
// intermediates back after the block) against the forward of the training graph (g->record
// true, every intermediate kept for the backward), in evaluation mode (no dropout), on a
// generated demo creature (train/demo_data.h): the features must be equal bit for bit, for
// the fused kernels and the reference compositions, with 1 and 2 threads, and the arena must
// peak far lower (a bound that does not grow with the number of blocks). Compiled in float
// (this file, linked with dfm_train) and in double (test_diffusion_net_inference_f64.c
// includes it).
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <omp.h>

#include "nn/diffusion_net.h"
#include "nn_test_common.h"
#include "train/demo_data.h"

static Mesh g_mesh;
static ShapeCtx g_ctx;
static int g_have;

#define TEST_K 16
#define TEST_WIDTH 24  // float: one vector block of 16 channels and a tail of 8 (spatial_gradient.c)

static int setup(void **s) {
    (void)s;
    DfmError err = {0};
    DemoDataOptions opt = demo_data_default_options();
    opt.freq_min = opt.freq_max = 14;  // 1,962 vertices
    int gt[1000];
    opt.n_gt = 1000;
    if (demo_shape_generate(&opt, 3, &g_mesh, gt, NULL, &err) || nn_test_mesh_ctx(&g_ctx, &g_mesh, TEST_K, &err)) {
        fprintf(stderr, "setup: %s\n", err.msg);
        return -1;
    }
    g_have = 1;
    return 0;
}

static int teardown(void **s) {
    (void)s;
    if (g_have) shape_ctx_free(&g_ctx);
    mesh_free(&g_mesh);
    return 0;
}

static DiffusionNetConfig test_config(int n_blocks) {
    DiffusionNetConfig cfg = diffusion_net_default_config();
    cfg.width = TEST_WIDTH;
    cfg.n_blocks = n_blocks;
    cfg.mlp_hidden[0] = cfg.mlp_hidden[1] = TEST_WIDTH;
    cfg.c_out = 12;
    cfg.k_eig = TEST_K;
    return cfg;
}

// One evaluation-mode forward of net on the test shape with xyz input; record says whether
// the graph keeps the intermediates. Outputs: out (V, c_out) copied, *peak the arena's peak.
static void forward(real *out, size_t *peak, DiffusionNet *net, bool record) {
    int V = g_ctx.nv;
    Graph g;
    graph_init(&g, 1 << 20, 5);
    g.training = false;
    g.record = record;
    real *xyz = malloc(sizeof(real) * (size_t)V * 3);
    assert_non_null(xyz);
    for (int i = 0; i < 3 * V; i++) xyz[i] = (real)g_mesh.verts[i];
    Tensor *x = graph_const(&g, V, 3, xyz);
    Tensor *y = diffusion_net_forward(&g, net, &g_ctx, x);
    if (!y) fprintf(stderr, "forward: %s\n", g.err.msg);
    assert_non_null(y);
    assert_int_equal(y->rows, V);
    assert_int_equal(y->cols, net->cfg.c_out);
    memcpy(out, y->data, sizeof(real) * tensor_numel(y));
    *peak = g.arena.peak;
    graph_free(&g);
    free(xyz);
}

static void init_net(DiffusionNet *net, int n_blocks, bool fused) {
    DfmError err = {0};
    DiffusionNetConfig cfg = test_config(n_blocks);
    cfg.fused = fused;
    assert_int_equal(diffusion_net_init(net, cfg, 3, 77, &err), 0);
    // diffusion times spread over [1e-3, 1e-1] (they start at 0, the clamp), so the
    // diffusion is not the identity
    Rng r;
    rng_seed(&r, 9);
    for (int b = 0; b < n_blocks; b++) {
        Tensor *t = net->blocks[b].diffusion.time;
        for (int c = 0; c < t->cols; c++) t->data[c] = (real)(1e-3 * pow(10.0, 2 * rng_uniform(&r)));
    }
}

// The inference features equal the training graph's bit for bit; returns the two peaks.
static void compare(int n_blocks, bool fused, int threads, size_t *peak_train, size_t *peak_infer) {
    if (!g_have) skip();
    int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    DiffusionNet net;
    init_net(&net, n_blocks, fused);
    size_t n = (size_t)g_ctx.nv * (size_t)net.cfg.c_out;
    real *a = malloc(sizeof(real) * n), *b = malloc(sizeof(real) * n);
    assert_non_null(a);
    assert_non_null(b);
    forward(a, peak_train, &net, true);
    forward(b, peak_infer, &net, false);
    size_t differ = 0;
    for (size_t i = 0; i < n; i++) differ += memcmp(&a[i], &b[i], sizeof(real)) != 0;
    if (differ)
        fprintf(stderr, "%zu of %zu features differ (blocks %d, fused %d, %d threads), max rel %g\n", differ, n,
                n_blocks, fused, threads, nn_test_rel_maxdiff(b, a, n));
    assert_true(differ == 0);
    // Not trivially equal: the network does something.
    double mx = 0;
    for (size_t i = 0; i < n; i++) mx = fmax(mx, fabs((double)a[i]));
    assert_true(mx > 1e-3);
    free(a);
    free(b);
    diffusion_net_free(&net);
    omp_set_num_threads(saved);
}

static void test_bit_identical(void **s) {
    (void)s;
    for (int fused = 1; fused >= 0; fused--)
        for (int threads = 1; threads <= 2; threads++) {
            size_t pt, pi;
            compare(4, fused, threads, &pt, &pi);
            compare(1, fused, threads, &pt, &pi);
        }
}

// The arena's peak of the inference forward does not grow with the blocks and stays under
// 8 (V, width) tensors plus the input and output (the training graph: about 9 per block).
static void test_memory_bound(void **s) {
    (void)s;
    size_t pt4, pi4, pt1, pi1;
    compare(4, true, 2, &pt4, &pi4);
    compare(1, true, 2, &pt1, &pi1);
    double vw = (double)g_ctx.nv * TEST_WIDTH * sizeof(real);
    fprintf(stderr, "arena peak per (V, width) tensor: training graph %.1f (4 blocks) %.1f (1 block); "
            "inference %.1f (4 blocks) %.1f (1 block)\n", pt4 / vw, pt1 / vw, pi4 / vw, pi1 / vw);
    assert_true(pt4 > 3 * pi4);
    assert_true((double)pi4 <= 8 * vw + (double)g_ctx.nv * (3 + 12) * sizeof(real) + 65536);
    assert_true(pi4 <= pi1 + 65536);
}

int main(int argc, char **argv) {
    (void)argc;
    nn_test_passive_omp(argv);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bit_identical),
        cmocka_unit_test(test_memory_bound),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
