// Learned-time spectral diffusion (diffusion.h): gradient check of the fused op in x and
// in the diffusion times, equality with the reference composition, the in-place clamp,
// and two properties (t → 0: projection on the basis; t → ∞: only the λ = 0 mode).
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "nn/diffusion.h"
#include "nn_test_common.h"

#include <omp.h>

typedef struct DCase {
    ShapeCtx *ctx;
    int fused;
} DCase;

// inputs: x (V, C), time (1, C)
static Tensor *diff_loss(Graph *g, Tensor *const *in, int n, void *vctx) {
    (void)n;
    DCase *c = vctx;
    Diffusion d = {in[1]->cols, in[1]};
    Tensor *y = c->fused ? diffusion_forward(g, &d, c->ctx, in[0]) : diffusion_forward_ref(g, &d, c->ctx, in[0]);
    return nn_test_weighted_sum(g, y, 5);
}

static void setup(ShapeCtx *ctx, ParamSet *ps, Tensor **in, int V, int K, int C) {
    assert_int_equal(nn_test_synthetic_ctx(ctx, V, K, 21), 0);
    params_init(ps);
    Rng r;
    rng_seed(&r, 3);
    in[0] = params_add(ps, "x", V, C);
    DfmError err = {0};
    Diffusion d;
    assert_int_equal(diffusion_init(&d, ps, "blk.diffusion", C, &err), 0);
    in[1] = d.time;
    assert_string_equal(in[1]->name, "blk.diffusion.time");
    for (int c = 0; c < C; c++) assert_true(in[1]->data[c] == 0);  // starts at 0
    nn_test_fill(in[0], &r, -1, 1);
    // times well above the clamp so ±eps stays differentiable; spread over decades
    for (int c = 0; c < C; c++) in[1]->data[c] = (real)(0.01 * pow(10.0, 2.0 * c / (C - 1)));
}

static void test_gradcheck_fused(void **s) {
    (void)s;
    ShapeCtx ctx;
    ParamSet ps;
    Tensor *in[2];
    setup(&ctx, &ps, in, 30, 8, 5);
    DCase c = {&ctx, 1};
    nn_test_run_gradcheck(diff_loss, in, 2, &c, 0, 0, 0);
    c.fused = 0;
    nn_test_run_gradcheck(diff_loss, in, 2, &c, 0, 0, 0);
    params_free(&ps);
    shape_ctx_free(&ctx);
}

static void test_fused_equals_reference(void **s) {
    (void)s;
    ShapeCtx ctx;
    ParamSet ps;
    Tensor *in[2];
    setup(&ctx, &ps, in, 200, 16, 12);
    DCase c = {&ctx, 1};
    double d = nn_test_fused_vs_ref(diff_loss, in, 2, &c, &c.fused, 1);
    assert_true(d >= 0 && d < 1e-12);
    params_free(&ps);
    shape_ctx_free(&ctx);
}

static void test_clamp(void **s) {
    (void)s;
    ParamSet ps;
    params_init(&ps);
    Diffusion d;
    DfmError err = {0};
    assert_int_equal(diffusion_init(&d, &ps, "d", 4, &err), 0);
    d.time->data[0] = -3;
    d.time->data[1] = 0;
    d.time->data[2] = 0.5;
    d.time->data[3] = NAN;
    diffusion_clamp_time(&d);
    assert_true(d.time->data[0] == (real)DIFFUSION_MIN_TIME);
    assert_true(d.time->data[1] == (real)DIFFUSION_MIN_TIME);
    assert_true(d.time->data[2] == (real)0.5);
    assert_true(d.time->data[3] == (real)DIFFUSION_MIN_TIME);
    assert_int_equal(diffusion_init(&d, &ps, "bad", 0, &err), -1);
    params_free(&ps);
}

// t ≈ 0: x_d = Φ Φᵀ M x; t huge: x_d = φ_0 φ_0ᵀ M x (the other modes die out).
static void test_limits(void **s) {
    (void)s;
    ShapeCtx ctx;
    ParamSet ps;
    Tensor *in[2];
    int V = 50, K = 6, C = 2;
    setup(&ctx, &ps, in, V, K, C);
    ctx.evals[0] = 0;  // a zero mode, as a Laplacian has
    Diffusion d = {C, in[1]};
    for (int mode = 0; mode < 2; mode++) {
        for (int c = 0; c < C; c++) d.time->data[c] = mode == 0 ? (real)1e-8 : (real)1e6;
        Graph g;
        graph_init(&g, 0, 1);
        Tensor *y = diffusion_forward(&g, &d, &ctx, in[0]);
        assert_non_null(y);
        int kmax = mode == 0 ? K : 1;
        for (int i = 0; i < V; i++)
            for (int c = 0; c < C; c++) {
                double ref = 0;
                for (int k = 0; k < kmax; k++) {
                    double coef = 0;
                    for (int j = 0; j < V; j++)
                        coef += ctx.evecs[j * K + k] * ctx.mass[j] * in[0]->data[j * C + c];
                    ref += ctx.evecs[i * K + k] * coef;
                }
                assert_true(fabs(y->data[i * C + c] - ref) < 1e-7);
            }
        graph_free(&g);
    }
    params_free(&ps);
    shape_ctx_free(&ctx);
}

static void test_bad_input(void **s) {
    (void)s;
    ShapeCtx ctx;
    ParamSet ps;
    Tensor *in[2];
    setup(&ctx, &ps, in, 20, 4, 3);
    Tensor *wrong = params_add(&ps, "wrong", 19, 3);
    Diffusion d = {3, in[1]};
    Graph g;
    graph_init(&g, 0, 1);
    assert_null(diffusion_forward(&g, &d, &ctx, wrong));
    assert_true(g.err.failed);
    assert_non_null(strstr(g.err.msg, "diffusion"));
    graph_free(&g);
    params_free(&ps);
    shape_ctx_free(&ctx);
}

// Large enough for the threaded kernel (blocks of rows per thread, partial sums added in
// thread order, several chunks per thread): fused with 1 and with 2 threads against the
// reference.
static void test_fused_equals_reference_threads(void **s) {
    (void)s;
    int n_v = nn_test_sanitizer() ? 1100 : 2100;
    ShapeCtx ctx;
    ParamSet ps;
    Tensor *in[2];
    setup(&ctx, &ps, in, n_v, 32, 16);
    DCase c = {&ctx, 1};
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        double d = nn_test_fused_vs_ref(diff_loss, in, 2, &c, &c.fused, 1);
        assert_true(d >= 0 && d < 1e-12);
    }
    omp_set_num_threads(2);
    params_free(&ps);
    shape_ctx_free(&ctx);
}

int main(int argc, char **argv) {
    (void)argc;
    nn_test_passive_omp(argv);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gradcheck_fused),
        cmocka_unit_test(test_fused_equals_reference),
        cmocka_unit_test(test_fused_equals_reference_threads),
        cmocka_unit_test(test_clamp),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
