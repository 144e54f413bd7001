// The fused linear op (linear.h): gradient check in double (two input parts, bias, ReLU,
// dropout in training mode; residual), equality with the reference composition of
// built-in ops, and the statistics of its counter-based dropout mask.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <omp.h>

#include "nn/linear.h"
#include "nn_test_common.h"

typedef struct LinCase {
    Activation act;
    double p;
    int residual;
    int fused;
    int training;
} LinCase;

// inputs: x1 (R,3), x2 (R,4), W (7,5), b (1,5) [, res (R,5)]
static Tensor *lin_loss(Graph *g, Tensor *const *in, int n, void *vctx) {
    const LinCase *c = vctx;
    g->training = c->training;
    Linear l = {7, 5, in[2], in[3]};
    Tensor *parts[2] = {in[0], in[1]};
    Tensor *res = n > 4 ? in[4] : NULL;
    Tensor *y;
    if (c->fused) {
        y = linear_forward_fused(g, &l, parts, 2, c->act, c->p, res);
    } else {
        y = linear_forward_ref(g, &l, ag_concat_cols(g, parts, 2));
        if (c->act == ACT_RELU) y = ag_relu(g, y);
        if (c->p > 0) y = ag_dropout(g, y, c->p);
        if (res) y = ag_add(g, y, res);
    }
    return nn_test_weighted_sum(g, y, 99);
}

static void make_inputs(ParamSet *ps, Tensor **in, int R, int with_res) {
    Rng r;
    rng_seed(&r, 7);
    in[0] = params_add(ps, "x1", R, 3);
    in[1] = params_add(ps, "x2", R, 4);
    in[2] = params_add(ps, "W", 7, 5);
    in[3] = params_add(ps, "b", 1, 5);
    if (with_res) in[4] = params_add(ps, "res", R, 5);
    for (int i = 0; i < 4 + with_res; i++) nn_test_fill(in[i], &r, -1, 1);
}

static void run_gradcheck(LinCase c) {
    ParamSet ps;
    params_init(&ps);
    Tensor *in[5];
    make_inputs(&ps, in, 11, c.residual);
    GradcheckOptions opt = gradcheck_default_options();
    GradcheckResult res;
    DfmError err = {0};
    int rc = gradcheck(lin_loss, in, 4 + c.residual, &c, opt, &res, &err);
    if (rc) fprintf(stderr, "gradcheck rc=%d %s worst input %d idx %d: %g vs %g\n", rc, err.msg,
                    res.worst_input, res.worst_index, res.worst_analytic, res.worst_numeric);
    assert_int_equal(rc, 0);
    assert_true(res.n_checked > 50);
    params_free(&ps);
}

static void test_gradcheck_relu_dropout(void **s) {
    (void)s;
    run_gradcheck((LinCase){ACT_RELU, 0.3, 0, 1, 1});
}
static void test_gradcheck_dropout_no_relu(void **s) {
    (void)s;
    run_gradcheck((LinCase){ACT_NONE, 0.5, 0, 1, 1});
}
static void test_gradcheck_residual(void **s) {
    (void)s;
    run_gradcheck((LinCase){ACT_NONE, 0.0, 1, 1, 1});
}

// Fused and reference agree (values and every gradient) when no dropout is active.
static void test_fused_equals_reference(void **s) {
    (void)s;
    for (int variant = 0; variant < 3; variant++) {
        LinCase c = {variant == 0 ? ACT_RELU : ACT_NONE, 0.5, variant == 2, 1, 0};
        if (variant == 2) c.p = 0;
        ParamSet ps;
        params_init(&ps);
        Tensor *in[5];
        make_inputs(&ps, in, 40, c.residual);
        int n = 4 + c.residual;
        double val[2];
        real *grads[2][5];
        for (int f = 0; f < 2; f++) {
            c.fused = f;
            params_zero_grad(&ps);
            Graph g;
            graph_init(&g, 0, 3);
            Tensor *loss = lin_loss(&g, in, n, &c);
            assert_non_null(loss);
            assert_int_equal(graph_backward(&g, loss), 0);
            val[f] = loss->data[0];
            for (int i = 0; i < n; i++) {
                grads[f][i] = malloc(sizeof(real) * tensor_numel(in[i]));
                memcpy(grads[f][i], in[i]->grad, sizeof(real) * tensor_numel(in[i]));
            }
            graph_free(&g);
        }
        assert_true(fabs(val[0] - val[1]) <= 1e-12 * (1 + fabs(val[1])));
        for (int i = 0; i < n; i++) {
            assert_true(nn_test_rel_maxdiff(grads[1][i], grads[0][i], tensor_numel(in[i])) < 1e-12);
            free(grads[0][i]);
            free(grads[1][i]);
        }
        params_free(&ps);
    }
}

// The mask keeps a fraction 1 - p of entries, scales kept ones by 1/(1-p), changes with
// the graph RNG and is off in eval mode.
static void test_dropout_statistics(void **s) {
    (void)s;
    const int R = 400, N = 250;
    ParamSet ps;
    params_init(&ps);
    Tensor *x = params_add(&ps, "x", R, 1);
    Tensor *W = params_add(&ps, "W", 1, N);
    for (int i = 0; i < R; i++) x->data[i] = 1;
    for (int j = 0; j < N; j++) W->data[j] = 1;
    Linear l = {1, N, W, NULL};
    Graph g;
    graph_init(&g, 0, 5);
    const double p = 0.3;
    Tensor *y1 = linear_forward_fused(&g, &l, &x, 1, ACT_NONE, p, NULL);
    Tensor *y2 = linear_forward_fused(&g, &l, &x, 1, ACT_NONE, p, NULL);
    assert_non_null(y1);
    assert_non_null(y2);
    long kept = 0, differ = 0;
    for (int i = 0; i < R * N; i++) {
        assert_true(y1->data[i] == 0 || fabs(y1->data[i] - 1 / (1 - p)) < 1e-12);
        kept += y1->data[i] != 0;
        differ += (y1->data[i] != 0) != (y2->data[i] != 0);
    }
    double frac = (double)kept / (R * N);
    assert_true(fabs(frac - (1 - p)) < 0.01);
    // independent masks disagree on 2p(1-p) = 42% of entries
    assert_true(fabs((double)differ / (R * N) - 2 * p * (1 - p)) < 0.01);
    g.training = false;
    Tensor *y3 = linear_forward_fused(&g, &l, &x, 1, ACT_NONE, p, NULL);
    for (int i = 0; i < R * N; i++) assert_true(y3->data[i] == 1);
    graph_free(&g);
    params_free(&ps);
}

// Wide enough for the threaded path (rows split between threads, several chunks per
// thread, per-thread dW and bias partials): fused (1 and 2 threads) against the reference
// composition, eval mode, with ReLU and with a residual that is also an input part (as in
// a DiffusionNet block). Also: training-mode dropout gives the same mask for 1 and 2 threads.
static Tensor *wide_loss(Graph *g, Tensor *const *in, int variant, int fused) {
    Linear l = {160, 96, in[2], in[3]};
    Tensor *parts[2] = {in[0], in[1]};  // (R, 96) and (R, 64)
    Tensor *res = variant == 1 ? in[0] : NULL;
    Activation act = variant == 0 ? ACT_RELU : ACT_NONE;
    double p = variant == 2 ? 0.5 : 0;
    Tensor *y;
    if (fused) {
        y = linear_forward_fused(g, &l, parts, 2, act, p, res);
    } else {
        y = linear_forward_ref(g, &l, ag_concat_cols(g, parts, 2));
        if (act == ACT_RELU) y = ag_relu(g, y);
        if (res) y = ag_add(g, y, res);
    }
    return nn_test_weighted_sum(g, y, 5);
}

static void test_fused_threads_and_chunks(void **s) {
    (void)s;
    const int R = nn_test_sanitizer() ? 900 : 1500;
    ParamSet ps;
    params_init(&ps);
    Rng r;
    rng_seed(&r, 17);
    Tensor *in[4] = {params_add(&ps, "x1", R, 96), params_add(&ps, "x2", R, 64),
                     params_add(&ps, "W", 160, 96), params_add(&ps, "b", 1, 96)};
    for (int i = 0; i < 4; i++) nn_test_fill(in[i], &r, -1, 1);
    for (int variant = 0; variant < 3; variant++) {
        // runs: 0 reference, 1 fused 1 thread, 2 fused 2 threads
        double val[3];
        real *grads[3][4];
        for (int run = 0; run < 3; run++) {
            if (variant == 2 && run == 0) continue;  // dropout masks differ from ag_dropout's
            omp_set_num_threads(run == 1 ? 1 : 2);
            params_zero_grad(&ps);
            Graph g;
            graph_init(&g, 0, 3);
            g.training = variant == 2;
            Tensor *loss = wide_loss(&g, in, variant, run > 0);
            assert_non_null(loss);
            assert_int_equal(graph_backward(&g, loss), 0);
            val[run] = loss->data[0];
            for (int i = 0; i < 4; i++) {
                grads[run][i] = malloc(sizeof(real) * tensor_numel(in[i]));
                memcpy(grads[run][i], in[i]->grad, sizeof(real) * tensor_numel(in[i]));
            }
            graph_free(&g);
        }
        for (int run = variant == 2 ? 2 : 1; run < 3; run++) {
            int ref = variant == 2 ? 1 : 0;
            assert_true(fabs(val[run] - val[ref]) <= 1e-11 * (1 + fabs(val[ref])));
            for (int i = 0; i < 4; i++)
                assert_true(nn_test_rel_maxdiff(grads[run][i], grads[ref][i], tensor_numel(in[i])) < 1e-11);
        }
        for (int run = variant == 2 ? 1 : 0; run < 3; run++)
            for (int i = 0; i < 4; i++) free(grads[run][i]);
    }
    omp_set_num_threads(2);
    params_free(&ps);
}

static void test_bad_shapes(void **s) {
    (void)s;
    ParamSet ps;
    params_init(&ps);
    Tensor *x = params_add(&ps, "x", 4, 3);
    Linear l;
    Rng r;
    rng_seed(&r, 1);
    DfmError err = {0};
    assert_int_equal(linear_init(&l, &ps, "lin", 5, 2, true, &r, &err), 0);
    assert_non_null(params_find(&ps, "lin.weight"));
    assert_non_null(params_find(&ps, "lin.bias"));
    // PyTorch default init bound 1/sqrt(in)
    for (int i = 0; i < 10; i++) assert_true(fabs(l.weight->data[i]) <= 1 / sqrt(5.0));
    Graph g;
    graph_init(&g, 0, 1);
    assert_null(linear_forward_fused(&g, &l, &x, 1, ACT_NONE, 0, NULL));
    assert_true(g.err.failed);
    assert_non_null(strstr(g.err.msg, "linear_fused"));
    graph_free(&g);
    assert_int_equal(linear_init(&l, &ps, "bad", 0, 2, true, &r, &err), -1);
    params_free(&ps);
}

int main(int argc, char **argv) {
    (void)argc;
    nn_test_passive_omp(argv);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gradcheck_relu_dropout),
        cmocka_unit_test(test_gradcheck_dropout_no_relu),
        cmocka_unit_test(test_gradcheck_residual),
        cmocka_unit_test(test_fused_equals_reference),
        cmocka_unit_test(test_dropout_statistics),
        cmocka_unit_test(test_fused_threads_and_chunks),
        cmocka_unit_test(test_bad_shapes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
