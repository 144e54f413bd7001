// Gradient checks, in double, of every op in the registry (src/learn/op_registry.h): the
// built-in ops over shapes including 1×1, single rows and columns, tall, wide and
// non-square, plus random ones; the fused ops of src/nn and src/fmap/ops on one small
// random case each (their own tests check more cases and compare with references).
// CHECKS[] holds, per op, its gradient check and a call of the op with a NULL input:
// test_every_op_has_a_check fails when a registered op has no row here, and each check
// must put its op on the tape (so a check cannot pass without running its op). Every op
// given a NULL input must report it in the sticky error, naming itself. The negative
// control below proves gradcheck catches a wrong backward. And every op descriptor defined
// under src/ must be in the registry.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "autograd/gradcheck.h"
#include "autograd/ops.h"
#include "autograd/params.h"
#include "fmap/ops/coupling.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/ops/losses.h"
#include "fmap/ops/multiplication_operators.h"
#include "fmap/ops/sinkhorn_loss.h"
#include "fmap/ops/wtfm_layer.h"
#include "learn/op_registry.h"
#include "nn/diffusion.h"
#include "nn/linear.h"
#include "nn/nn_test_common.h"
#include "nn/spatial_gradient.h"
#include "test_util.h"

typedef struct Shape {
    int r, c;
} Shape;

// Fixed shapes: 1×1, a row, a column, tall, wide, square, non-square.
static const Shape SHAPES[] = {{1, 1}, {1, 7}, {9, 1}, {17, 3}, {3, 17}, {6, 6}, {5, 8}};
#define N_FIXED ((int)(sizeof SHAPES / sizeof SHAPES[0]))
#define N_RANDOM 3  // plus this many random shapes per op

// The op under test with its non-tensor arguments, and the weights W of the loss
// L = Σ W ⊙ op(inputs): random W so that every output entry gets a distinct gradient.
typedef struct Ctx {
    const OpDesc *op;
    int ta, tb;        // matmul
    int c0, c1;        // slice_cols
    double s;          // scale
    double p;          // dropout
    const real *v;     // scale_rows
    const CsrMatrix *S;  // spmm
    real *w;           // (wr, wc)
    int wr, wc;
    real *bconst;      // if set: the second operand is this constant (br, bc), no gradient
    int br, bc;
} Ctx;

static Tensor *apply(Graph *g, Tensor *const *in_, int n, const Ctx *c) {
    Tensor *in[TAPE_MAX_IN];
    for (int k = 0; k < n; k++) in[k] = in_[k];
    if (c->bconst) in[n++] = graph_const(g, c->br, c->bc, c->bconst);
    const OpDesc *op = c->op;
    if (op == &OP_MATMUL) return ag_matmul(g, in[0], in[1], c->ta, c->tb);
    if (op == &OP_ADD) return ag_add(g, in[0], in[1]);
    if (op == &OP_SUB) return ag_sub(g, in[0], in[1]);
    if (op == &OP_MUL) return ag_mul(g, in[0], in[1]);
    if (op == &OP_ADD_BIAS) return ag_add_bias(g, in[0], in[1]);
    if (op == &OP_SCALE) return ag_scale(g, in[0], c->s);
    if (op == &OP_RELU) return ag_relu(g, in[0]);
    if (op == &OP_TANH) return ag_tanh(g, in[0]);
    if (op == &OP_EXP) return ag_exp(g, in[0]);
    if (op == &OP_DROPOUT) return ag_dropout(g, in[0], c->p);
    if (op == &OP_CONCAT_COLS) return ag_concat_cols(g, in, n);
    if (op == &OP_SLICE_COLS) return ag_slice_cols(g, in[0], c->c0, c->c1);
    if (op == &OP_SCALE_ROWS) return ag_scale_rows(g, in[0], c->v);
    if (op == &OP_SPMM) return ag_spmm(g, c->S, in[0]);
    if (op == &OP_SUM) return ag_sum(g, in[0]);
    if (op == &OP_MEAN) return ag_mean(g, in[0]);
    if (op == &OP_SQNORM) return ag_sqnorm(g, in[0]);
    return NULL;
}

// The op is applied twice, L = Σ W ⊙ (op(x) + op(x)/2), so that a backward that
// overwrites instead of accumulating into the input gradients fails the check.
static Tensor *weighted_loss(Graph *g, Tensor *const *in, int n, void *vctx) {
    Ctx *c = vctx;
    Tensor *y = apply(g, in, n, c), *y2 = apply(g, in, n, c);
    if (!y || !y2) return NULL;
    if (y->rows != c->wr || y->cols != c->wc)
        return graph_fail(g, "test", y, NULL, "output shape changed between calls");
    Tensor *w = graph_const(g, c->wr, c->wc, c->w);
    return ag_sum(g, ag_mul(g, ag_add(g, y, ag_scale(g, y2, 0.5)), w));
}

typedef struct Tol {
    double atol, rtol;
} Tol;

// The number of gradient checks run whose loss had `op` on its tape.
static int n_checks_run;

static bool tape_has(const Graph *g, const OpDesc *op) {
    for (int i = 0; i < g->n_tape; i++)
        if (g->tape[i].op == op) return true;
    return false;
}

// Builds fn's loss once and fails unless op is on its tape (the check exercises the op).
static void expect_on_tape(const OpDesc *op, GradcheckFn fn, Tensor *const *in, int n, void *ctx,
                           const char *what) {
    Graph g;
    graph_init(&g, 1 << 20, 7);
    Tensor *l = fn(&g, in, n, ctx);
    if (!l) fail_msg("%s %s: forward failed: %s", op->name, what, g.err.msg);
    if (!tape_has(&g, op)) fail_msg("%s %s: the checked loss does not record the op", op->name, what);
    graph_free(&g);
}

// Runs gradcheck of c on inputs; W is drawn for the output shape. Counts the checks.
static void check(Ctx *c, Tensor **in, int n, Tol tol, Rng *rng, const char *what) {
    Graph g;
    graph_init(&g, 1 << 20, 7);
    Tensor *y = apply(&g, in, n, c);
    if (!y) fail_msg("%s: forward failed: %s", what, g.err.msg);
    if (!tape_has(&g, c->op)) fail_msg("%s %s: the op recorded nothing", c->op->name, what);
    c->wr = y->rows;
    c->wc = y->cols;
    graph_free(&g);
    c->w = malloc(sizeof(real) * (size_t)c->wr * (size_t)c->wc);
    for (int i = 0; i < c->wr * c->wc; i++) c->w[i] = (real)(2 * rng_uniform(rng) - 1);
    GradcheckOptions o = gradcheck_default_options();
    o.atol = tol.atol;
    o.rtol = tol.rtol;
    o.seed = 42;
    GradcheckResult r;
    DfmError err;
    dfm_error_clear(&err);
    int st = gradcheck(weighted_loss, in, n, c, o, &r, &err);
    free(c->w);
    c->w = NULL;
    if (st != 0)
        fail_msg("%s %s: gradcheck status %d (%s): %d of %d entries fail, worst input %d entry "
                 "%d analytic %.10g numeric %.10g (abs err %.3g)", c->op->name, what, st,
                 err.msg, r.n_failed, r.n_checked, r.worst_input, r.worst_index,
                 r.worst_analytic, r.worst_numeric, r.max_abs_err);
    assert_true(r.n_checked > 0);
    n_checks_run++;
}

// A parameter with entries uniform in [-1, 1]; away > 0 pushes them to |x| ≥ away.
static Tensor *rand_input(ParamSet *ps, int r, int c, Rng *rng, double away) {
    char name[32];
    snprintf(name, sizeof name, "x%d", ps->n);
    Tensor *t = params_add(ps, name, r, c);
    assert_non_null(t);
    params_init_uniform(t, 1.0, rng);
    if (away > 0)
        for (size_t i = 0; i < tensor_numel(t); i++)
            t->data[i] = (real)(t->data[i] >= 0 ? away + t->data[i] : -away + t->data[i]);
    return t;
}

static Shape shape_k(int k, Rng *rng) {
    if (k < N_FIXED) return SHAPES[k];
    Shape s = {1 + (int)rng_below(rng, 12), 1 + (int)rng_below(rng, 12)};
    return s;
}

#define FOR_SHAPES(s, rng) \
    for (int k_ = 0; k_ < N_FIXED + N_RANDOM; k_++) \
        for (Shape s = shape_k(k_, rng), *once_ = &s; once_; once_ = NULL)

static const Tol TOL_DEFAULT = {1e-7, 1e-5};

// ---- one check per op --------------------------------------------------------------

static void check_const_second(const OpDesc *op, Rng *rng);

static void check_matmul(Rng *rng) {
    // (m, k, n): scalars, inner dimension 1, tall, wide, square, non-square.
    static const int MKN[][3] = {{1, 1, 1}, {1, 5, 1}, {7, 1, 3}, {17, 4, 3},
                                 {3, 4, 17}, {6, 6, 6}, {5, 2, 9}};
    for (int ta = 0; ta < 2; ta++)
        for (int tb = 0; tb < 2; tb++)
            for (int q = 0; q < 7 + N_RANDOM; q++) {
                int m, k, n;
                if (q < 7) {
                    m = MKN[q][0], k = MKN[q][1], n = MKN[q][2];
                } else {
                    m = 1 + (int)rng_below(rng, 10), k = 1 + (int)rng_below(rng, 10);
                    n = 1 + (int)rng_below(rng, 10);
                }
                ParamSet ps;
                params_init(&ps);
                Tensor *in[2] = {ta ? rand_input(&ps, k, m, rng, 0) : rand_input(&ps, m, k, rng, 0),
                                 tb ? rand_input(&ps, n, k, rng, 0) : rand_input(&ps, k, n, rng, 0)};
                Ctx c = {.op = &OP_MATMUL, .ta = ta, .tb = tb};
                char what[128];
                snprintf(what, sizeof what, "ta=%d tb=%d m=%d k=%d n=%d", ta, tb, m, k, n);
                check(&c, in, 2, (Tol){1e-6, 1e-5}, rng, what);
                params_free(&ps);
            }
    check_const_second(&OP_MATMUL, rng);
}

// matmul and the binary ops with a constant second operand: only the first input gets a
// gradient, and backward must not touch the constant.
static void check_const_second(const OpDesc *op, Rng *rng) {
    for (int ta = 0; ta < 2; ta++)
        for (int tb = 0; tb < 2; tb++) {
            if (op != &OP_MATMUL && (ta || tb)) continue;
            int m = 4, k = op == &OP_MATMUL ? 3 : 5, n = 5;
            ParamSet ps;
            params_init(&ps);
            Tensor *in[1] = {ta ? rand_input(&ps, k, m, rng, 0) : rand_input(&ps, m, k, rng, 0)};
            Ctx c = {.op = op, .ta = ta, .tb = tb};
            c.br = op != &OP_MATMUL ? m : tb ? n : k;
            c.bc = op != &OP_MATMUL ? k : tb ? k : n;
            c.bconst = malloc(sizeof(real) * (size_t)(c.br * c.bc));
            for (int i = 0; i < c.br * c.bc; i++) c.bconst[i] = (real)(2 * rng_uniform(rng) - 1);
            char what[128];
            snprintf(what, sizeof what, "constant second operand, ta=%d tb=%d", ta, tb);
            check(&c, in, 1, (Tol){1e-6, 1e-5}, rng, what);
            free(c.bconst);
            params_free(&ps);
        }
}

static void check_binary(const OpDesc *op, Rng *rng) {
    check_const_second(op, rng);
    FOR_SHAPES(s, rng) {
        ParamSet ps;
        params_init(&ps);
        Tensor *in[2] = {rand_input(&ps, s.r, s.c, rng, 0), rand_input(&ps, s.r, s.c, rng, 0)};
        Ctx c = {.op = op};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d)", s.r, s.c);
        check(&c, in, 2, TOL_DEFAULT, rng, what);
        params_free(&ps);
    }
}
static void check_add(Rng *rng) { check_binary(&OP_ADD, rng); }
static void check_sub(Rng *rng) { check_binary(&OP_SUB, rng); }
static void check_mul(Rng *rng) { check_binary(&OP_MUL, rng); }

static void check_add_bias(Rng *rng) {
    FOR_SHAPES(s, rng) {
        ParamSet ps;
        params_init(&ps);
        Tensor *in[2] = {rand_input(&ps, s.r, s.c, rng, 0), rand_input(&ps, 1, s.c, rng, 0)};
        Ctx c = {.op = &OP_ADD_BIAS};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d)", s.r, s.c);
        check(&c, in, 2, TOL_DEFAULT, rng, what);
        params_free(&ps);
    }
}

// One-input ops; away keeps relu inputs off its kink at 0 (|x| ≥ 0.1 ≫ eps).
static void check_unary(Ctx c, double away, Tol tol, Rng *rng) {
    FOR_SHAPES(s, rng) {
        ParamSet ps;
        params_init(&ps);
        Tensor *in[1] = {rand_input(&ps, s.r, s.c, rng, away)};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d)", s.r, s.c);
        check(&c, in, 1, tol, rng, what);
        params_free(&ps);
    }
}
static void check_scale(Rng *rng) { check_unary((Ctx){.op = &OP_SCALE, .s = -1.7}, 0, TOL_DEFAULT, rng); }
static void check_relu(Rng *rng) { check_unary((Ctx){.op = &OP_RELU}, 0.1, TOL_DEFAULT, rng); }
static void check_tanh(Rng *rng) { check_unary((Ctx){.op = &OP_TANH}, 0, TOL_DEFAULT, rng); }
static void check_exp(Rng *rng) { check_unary((Ctx){.op = &OP_EXP}, 0, (Tol){1e-6, 1e-5}, rng); }
static void check_dropout(Rng *rng) {
    // The mask is fixed: gradcheck re-seeds g->rng before every evaluation.
    check_unary((Ctx){.op = &OP_DROPOUT, .p = 0.3}, 0, TOL_DEFAULT, rng);
    check_unary((Ctx){.op = &OP_DROPOUT, .p = 0.75}, 0, TOL_DEFAULT, rng);
}
static void check_sum(Rng *rng) { check_unary((Ctx){.op = &OP_SUM}, 0, TOL_DEFAULT, rng); }
static void check_mean(Rng *rng) { check_unary((Ctx){.op = &OP_MEAN}, 0, TOL_DEFAULT, rng); }
static void check_sqnorm(Rng *rng) { check_unary((Ctx){.op = &OP_SQNORM}, 0, TOL_DEFAULT, rng); }

static void check_concat_cols(Rng *rng) {
    FOR_SHAPES(s, rng) {
        for (int n = 1; n <= 3; n++) {
            ParamSet ps;
            params_init(&ps);
            Tensor *in[3];
            for (int k = 0; k < n; k++) in[k] = rand_input(&ps, s.r, k == 1 ? 2 : s.c + k, rng, 0);
            Ctx c = {.op = &OP_CONCAT_COLS};
            char what[128];
            snprintf(what, sizeof what, "%d inputs, %d rows", n, s.r);
            check(&c, in, n, TOL_DEFAULT, rng, what);
            params_free(&ps);
        }
    }
}

static void check_slice_cols(Rng *rng) {
    FOR_SHAPES(s, rng) {
        ParamSet ps;
        params_init(&ps);
        Tensor *in[1] = {rand_input(&ps, s.r, s.c, rng, 0)};
        int c0 = (int)rng_below(rng, (uint64_t)s.c);
        int c1 = c0 + 1 + (int)rng_below(rng, (uint64_t)(s.c - c0));
        Ctx c = {.op = &OP_SLICE_COLS, .c0 = c0, .c1 = c1};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d)[:, %d:%d]", s.r, s.c, c0, c1);
        check(&c, in, 1, TOL_DEFAULT, rng, what);
        params_free(&ps);
    }
}

static void check_scale_rows(Rng *rng) {
    FOR_SHAPES(s, rng) {
        ParamSet ps;
        params_init(&ps);
        Tensor *in[1] = {rand_input(&ps, s.r, s.c, rng, 0)};
        real *v = malloc(sizeof(real) * (size_t)s.r);
        for (int i = 0; i < s.r; i++) v[i] = (real)(4 * rng_uniform(rng) - 2);
        Ctx c = {.op = &OP_SCALE_ROWS, .v = v};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d)", s.r, s.c);
        check(&c, in, 1, TOL_DEFAULT, rng, what);
        free(v);
        params_free(&ps);
    }
}

// A random (R, V) CSR matrix of density ~0.4 with empty rows allowed and, in some rows,
// a repeated column (legal in CSR: the entries add).
static CsrMatrix random_csr(int R, int V, Rng *rng) {
    CsrMatrix S = {.rows = R, .cols = V};
    S.rowptr = malloc(sizeof(int) * (size_t)(R + 1));
    int cap = R * V + R + 1;
    S.colind = malloc(sizeof(int) * (size_t)cap);
    S.val = malloc(sizeof(real) * (size_t)cap);
    S.rowptr[0] = 0;
    int nnz = 0;
    for (int i = 0; i < R; i++) {
        for (int j = 0; j < V; j++)
            if (rng_uniform(rng) < 0.4) {
                S.colind[nnz] = j;
                S.val[nnz++] = (real)(2 * rng_uniform(rng) - 1);
            }
        if (V > 0 && rng_uniform(rng) < 0.2) {
            S.colind[nnz] = (int)rng_below(rng, (uint64_t)V);
            S.val[nnz++] = (real)(2 * rng_uniform(rng) - 1);
        }
        S.rowptr[i + 1] = nnz;
    }
    S.nnz = nnz;
    return S;
}

static void check_spmm(Rng *rng) {
    FOR_SHAPES(s, rng) {
        int V = 1 + (int)rng_below(rng, 10);  // x (V, s.c), S (s.r, V)
        ParamSet ps;
        params_init(&ps);
        Tensor *in[1] = {rand_input(&ps, V, s.c, rng, 0)};
        CsrMatrix S = random_csr(s.r, V, rng);
        Ctx c = {.op = &OP_SPMM, .S = &S};
        char what[128];
        snprintf(what, sizeof what, "(%dx%d sparse, nnz %d)·(%dx%d)", s.r, V, S.nnz, V, s.c);
        check(&c, in, 1, TOL_DEFAULT, rng, what);
        free(S.rowptr);
        free(S.colind);
        free(S.val);
        params_free(&ps);
    }
}

// ---- the fused ops of src/nn and src/fmap/ops: one small random case each -------------

// Gradient check of the loss fn builds on inputs in (n), after proving that the loss
// records op. eps 0: gradcheck's default.
static void check_op(const OpDesc *op, GradcheckFn fn, Tensor *const *in, int n, void *ctx, Tol tol,
                     double eps, const char *what) {
    expect_on_tape(op, fn, in, n, ctx, what);
    GradcheckOptions o = gradcheck_default_options();
    o.atol = tol.atol;
    o.rtol = tol.rtol;
    o.seed = 42;
    if (eps > 0) o.eps = eps;
    GradcheckResult r;
    DfmError err;
    dfm_error_clear(&err);
    int st = gradcheck(fn, in, n, ctx, o, &r, &err);
    if (st != 0)
        fail_msg("%s %s: gradcheck status %d (%s): %d of %d entries fail, worst input %d entry %d "
                 "analytic %.10g numeric %.10g (abs err %.3g)", op->name, what, st, err.msg, r.n_failed,
                 r.n_checked, r.worst_input, r.worst_index, r.worst_analytic, r.worst_numeric, r.max_abs_err);
    assert_true(r.n_checked > 0);
    n_checks_run++;
}

// L = Σ W ⊙ (y1 + y2/2) for two applications of the op (random fixed W): a backward that
// overwrites instead of accumulating fails, as for the built-in ops.
static Tensor *twice_weighted(Graph *g, Tensor *y1, Tensor *y2) {
    if (!y1 || !y2) return NULL;
    return nn_test_weighted_sum(g, ag_add(g, y1, ag_scale(g, y2, 0.5)), 5);
}

static void fill_normal(double *x, int n, Rng *rng) {
    for (int i = 0; i < n; i++) x[i] = rng_normal(rng);
}

// Ascending eigenvalue-like values (n), starting at 0.
static void fill_evals(double *ev, int n, Rng *rng) {
    ev[0] = 0;
    for (int i = 1; i < n; i++) ev[i] = ev[i - 1] + 0.2 + rng_uniform(rng);
}

// linear_fused: inputs parts[0..n_parts), weight, bias[, residual].
typedef struct LinCase {
    int n_parts, in, out, residual;
    Activation act;
    double p;
} LinCase;
static Tensor *linear_once(Graph *g, Tensor *const *in, const LinCase *c) {
    Linear l = {c->in, c->out, in[c->n_parts], in[c->n_parts + 1]};
    return linear_forward_fused(g, &l, in, c->n_parts, c->act, c->p, c->residual ? in[c->n_parts + 2] : NULL);
}
static Tensor *linear_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    return twice_weighted(g, linear_once(g, in, ctx), linear_once(g, in, ctx));
}
static void check_linear_fused(Rng *rng) {
    // Two parts with relu and dropout (the mask is fixed: gradcheck re-seeds g->rng); then the
    // residual form (no activation, no dropout).
    for (int residual = 0; residual < 2; residual++) {
        ParamSet ps;
        params_init(&ps);
        const int R = 9, c0 = 3, c1 = 4, out = 5;
        LinCase c = {2, c0 + c1, out, residual, residual ? ACT_NONE : ACT_RELU, residual ? 0.0 : 0.3};
        Tensor *in[5] = {rand_input(&ps, R, c0, rng, 0), rand_input(&ps, R, c1, rng, 0),
                         rand_input(&ps, c0 + c1, out, rng, 0), rand_input(&ps, 1, out, rng, 0),
                         residual ? rand_input(&ps, R, out, rng, 0) : NULL};
        check_op(&OP_LINEAR_FUSED, linear_loss, in, 4 + residual, &c, TOL_DEFAULT, 0,
                 residual ? "residual" : "relu, dropout 0.3");
        params_free(&ps);
    }
}

// diffusion_spectral: inputs x (V, C), time (1, C).
static Tensor *diffusion_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    Diffusion d = {in[1]->cols, in[1]};
    return twice_weighted(g, diffusion_forward(g, &d, ctx, in[0]), diffusion_forward(g, &d, ctx, in[0]));
}
static void check_diffusion_spectral(Rng *rng) {
    ShapeCtx ctx;
    assert_int_equal(nn_test_synthetic_ctx(&ctx, 20, 6, 21), 0);
    ParamSet ps;
    params_init(&ps);
    Tensor *in[2] = {rand_input(&ps, 20, 4, rng, 0), rand_input(&ps, 1, 4, rng, 0)};
    for (int c = 0; c < 4; c++) in[1]->data[c] = (real)(0.01 * pow(10.0, c / 1.5));  // times > 0, decades
    check_op(&OP_DIFFUSION_SPECTRAL, diffusion_loss, in, 2, &ctx, TOL_DEFAULT, 0, "V=20 K=6 C=4");
    params_free(&ps);
    shape_ctx_free(&ctx);
}

// gradient_features: inputs x_d (V, C), A_re, A_im (C, C). C = 10: one full channel block
// of the fused kernel and a remainder.
static Tensor *gradient_features_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    GradientFeatures gf = {in[0]->cols, in[1], in[2]};
    return twice_weighted(g, gradient_features_forward(g, &gf, ctx, in[0]),
                          gradient_features_forward(g, &gf, ctx, in[0]));
}
static void check_gradient_features(Rng *rng) {
    ShapeCtx ctx;
    assert_int_equal(nn_test_synthetic_ctx(&ctx, 20, 6, 22), 0);
    ParamSet ps;
    params_init(&ps);
    Tensor *in[3] = {rand_input(&ps, 20, 10, rng, 0), rand_input(&ps, 10, 10, rng, 0), rand_input(&ps, 10, 10, rng, 0)};
    check_op(&OP_GRADIENT_FEATURES, gradient_features_loss, in, 3, &ctx, TOL_DEFAULT, 0, "V=20 C=10");
    params_free(&ps);
    shape_ctx_free(&ctx);
}

// fmap_layer: inputs A (k, P), B (k, P); both masks.
typedef struct LayerCase {
    double evx[6], evy[6];
    FmapLayerOptions opt;
} LayerCase;
static Tensor *fmap_layer_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const LayerCase *c = ctx;
    return twice_weighted(g, fmap_layer(g, in[0], in[1], c->evx, c->evy, c->opt),
                          fmap_layer(g, in[0], in[1], c->evx, c->evy, c->opt));
}
static void check_fmap_layer(Rng *rng) {
    for (int m = 0; m < 2; m++) {
        LayerCase c = {.opt = fmap_layer_default_options()};
        c.opt.mask = m ? FMAP_MASK_RESOLVENT : FMAP_MASK_LAPLACIAN;
        c.opt.mu = m ? 1.0 : 1e-2;
        fill_evals(c.evx, 6, rng);
        fill_evals(c.evy, 6, rng);
        ParamSet ps;
        params_init(&ps);
        Tensor *in[2] = {rand_input(&ps, 6, 13, rng, 0), rand_input(&ps, 6, 13, rng, 0)};
        check_op(&OP_FMAP_LAYER, fmap_layer_loss, in, 2, &c, (Tol){1e-6, 1e-4}, 1e-5, fmap_mask_name(c.opt.mask));
        params_free(&ps);
    }
}

// The SURFMNet terms and the supervised loss: inputs C_xy, C_yx (k, k) (and the operators).
enum { K_LOSS = 4 };
typedef struct LossCase {
    const OpDesc *op;
    int two_maps;  // orthogonality, Laplacian: with C_yx (1) or C_xy only (0)
    double evx[K_LOSS], evy[K_LOSS];
    double c_gt[K_LOSS * K_LOSS];
} LossCase;
static Tensor *loss_once(Graph *g, Tensor *const *in, const LossCase *c) {
    Tensor *cyx = c->two_maps ? in[1] : NULL;
    if (c->op == &OP_FMAP_LOSS_BIJECTIVITY) return fmap_loss_bijectivity(g, in[0], in[1]);
    if (c->op == &OP_FMAP_LOSS_ORTHOGONALITY) return fmap_loss_orthogonality(g, in[0], cyx);
    if (c->op == &OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY)
        return fmap_loss_laplacian_commutativity(g, in[0], cyx, c->evx, c->evy, 0.0);
    if (c->op == &OP_FMAP_LOSS_SUPERVISED) return fmap_loss_supervised(g, in[0], c->c_gt);
    // descriptor commutativity: in = {C_xy, ops_x, ops_y, C_yx}
    return fmap_loss_descriptor_commutativity(g, in[0], c->two_maps ? in[3] : NULL, in[1], in[2]);
}
static Tensor *fmap_loss_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    return twice_weighted(g, loss_once(g, in, ctx), loss_once(g, in, ctx));
}
static void check_fmap_loss(const OpDesc *op, Rng *rng) {
    const int desc = op == &OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY;
    for (int two = 0; two < 2; two++) {
        if (op == &OP_FMAP_LOSS_BIJECTIVITY && !two) continue;  // it needs both maps
        if (op == &OP_FMAP_LOSS_SUPERVISED && two) continue;    // one map
        LossCase c = {.op = op, .two_maps = two};
        fill_evals(c.evx, K_LOSS, rng);
        fill_evals(c.evy, K_LOSS, rng);
        fill_normal(c.c_gt, K_LOSS * K_LOSS, rng);
        ParamSet ps;
        params_init(&ps);
        Tensor *in[4];
        int n;
        in[0] = rand_input(&ps, K_LOSS, K_LOSS, rng, 0);
        if (desc) {  // in = {C_xy, ops_x, ops_y[, C_yx]}: two operators per shape
            in[1] = rand_input(&ps, 2 * K_LOSS, K_LOSS, rng, 0);
            in[2] = rand_input(&ps, 2 * K_LOSS, K_LOSS, rng, 0);
            in[3] = rand_input(&ps, K_LOSS, K_LOSS, rng, 0);
            n = two ? 4 : 3;
        } else {  // in = {C_xy[, C_yx]}
            in[1] = rand_input(&ps, K_LOSS, K_LOSS, rng, 0);
            n = two ? 2 : 1;
        }
        check_op(op, fmap_loss_loss, in, n, &c, (Tol){1e-6, 1e-5}, 0, two ? "both maps" : "one map");
        params_free(&ps);
    }
}
static void check_fmap_loss_bijectivity(Rng *rng) { check_fmap_loss(&OP_FMAP_LOSS_BIJECTIVITY, rng); }
static void check_fmap_loss_orthogonality(Rng *rng) { check_fmap_loss(&OP_FMAP_LOSS_ORTHOGONALITY, rng); }
static void check_fmap_loss_laplacian(Rng *rng) { check_fmap_loss(&OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY, rng); }
static void check_fmap_loss_descriptor(Rng *rng) { check_fmap_loss(&OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY, rng); }
static void check_fmap_loss_supervised(Rng *rng) { check_fmap_loss(&OP_FMAP_LOSS_SUPERVISED, rng); }

// fmap_multiplication_operators: input f (V, P); Φ (V, big_k), k < big_k, repeated columns.
typedef struct MultCase {
    double evecs[12 * 5], mass[12];
    int cols[4];
} MultCase;
static Tensor *multop_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const MultCase *c = ctx;
    return twice_weighted(g, fmap_multiplication_operators(g, in[0], c->evecs, 5, c->mass, 4, c->cols, 4),
                          fmap_multiplication_operators(g, in[0], c->evecs, 5, c->mass, 4, c->cols, 4));
}
static void check_fmap_multiplication_operators(Rng *rng) {
    MultCase c = {.cols = {0, 2, 2, 3}};
    fill_normal(c.evecs, 12 * 5, rng);
    for (int v = 0; v < 12; v++) c.mass[v] = 0.5 + rng_uniform(rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *in[1] = {rand_input(&ps, 12, 4, rng, 0)};
    check_op(&OP_FMAP_MULTIPLICATION_OPERATORS, multop_loss, in, 1, &c, TOL_DEFAULT, 0, "V=12 k=4");
    params_free(&ps);
}

// fmap_loss_coupling: inputs C (k, k), f_src (V_src, P), f_tgt (V_tgt, P); sampled vertices.
typedef struct CouplingCase {
    double phs[15 * 5], pht[12 * 5], ms[15], mt[12];
    int ss[10], st[8];
    CouplingShape src, tgt;
} CouplingCase;
static Tensor *coupling_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const CouplingCase *c = ctx;
    return twice_weighted(g, fmap_loss_coupling(g, in[0], in[1], in[2], &c->src, &c->tgt, 0.5),
                          fmap_loss_coupling(g, in[0], in[1], in[2], &c->src, &c->tgt, 0.5));
}
static void check_fmap_loss_coupling(Rng *rng) {
    CouplingCase *c = calloc(1, sizeof *c);
    fill_normal(c->phs, 15 * 5, rng);
    fill_normal(c->pht, 12 * 5, rng);
    for (int v = 0; v < 15; v++) c->ms[v] = 0.5 + rng_uniform(rng);
    for (int v = 0; v < 12; v++) c->mt[v] = 0.5 + rng_uniform(rng);
    for (int i = 0; i < 10; i++) c->ss[i] = (3 * i + 1) % 15;
    for (int i = 0; i < 8; i++) c->st[i] = (5 * i + 2) % 12;
    c->src = (CouplingShape){.basis = {.nv = 15, .ld = 5, .evecs = c->phs, .mass = c->ms}, .samples = c->ss, .n = 10};
    c->tgt = (CouplingShape){.basis = {.nv = 12, .ld = 5, .evecs = c->pht, .mass = c->mt}, .samples = c->st, .n = 8};
    ParamSet ps;
    params_init(&ps);
    Tensor *in[3] = {rand_input(&ps, 4, 4, rng, 0), rand_input(&ps, 15, 3, rng, 0.1), rand_input(&ps, 12, 3, rng, 0.1)};
    check_op(&OP_FMAP_LOSS_COUPLING, coupling_loss, in, 3, c, TOL_DEFAULT, 0, "k=4 P=3, 10 and 8 samples");
    params_free(&ps);
    free(c);
}

// wtfm_layer: inputs A (k, P), B (k, P); both solves, 3 scales, with and without the mask term.
typedef struct WtfmCase {
    double evx[6], evy[6];
    WtfmLayerOptions opt;
} WtfmCase;
static Tensor *wtfm_layer_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const WtfmCase *c = ctx;
    return twice_weighted(g, wtfm_layer(g, in[0], in[1], c->evx, c->evy, c->opt),
                          wtfm_layer(g, in[0], in[1], c->evx, c->evy, c->opt));
}
static void check_wtfm_layer(Rng *rng) {
    for (int m = 0; m < 2; m++) {
        WtfmCase c = {.opt = wtfm_layer_default_options()};
        c.opt.solve = m ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER;
        c.opt.n_scales = 3;
        c.opt.fm.mu = m ? 1e-2 : 0.0;
        fill_evals(c.evx, 6, rng);
        fill_evals(c.evy, 6, rng);
        ParamSet ps;
        params_init(&ps);
        Tensor *in[2] = {rand_input(&ps, 6, 13, rng, 0), rand_input(&ps, 6, 13, rng, 0)};
        check_op(&OP_WTFM_LAYER, wtfm_layer_loss, in, 2, &c, (Tol){1e-6, 1e-4}, 1e-5, wtfm_solve_name(c.opt.solve));
        params_free(&ps);
    }
}

// fmap_loss_sinkhorn: input C (k, k); bases with sampled vertices; 5 iterations.
typedef struct SinkhornCase {
    double phx[14 * 4], phy[12 * 4];
    int sx[9], sy[7];
    SinkhornShape x, y;
} SinkhornCase;
static Tensor *sinkhorn_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const SinkhornCase *c = ctx;
    return twice_weighted(g, fmap_loss_sinkhorn(g, in[0], &c->x, &c->y, 0.2, 5),
                          fmap_loss_sinkhorn(g, in[0], &c->x, &c->y, 0.2, 5));
}
static void check_fmap_loss_sinkhorn(Rng *rng) {
    SinkhornCase *c = calloc(1, sizeof *c);
    fill_normal(c->phx, 14 * 4, rng);
    fill_normal(c->phy, 12 * 4, rng);
    for (int i = 0; i < 9; i++) c->sx[i] = (3 * i + 1) % 14;
    for (int i = 0; i < 7; i++) c->sy[i] = (5 * i + 2) % 12;
    c->x = (SinkhornShape){.basis = {.nv = 14, .ld = 4, .evecs = c->phx}, .samples = c->sx, .n = 9};
    c->y = (SinkhornShape){.basis = {.nv = 12, .ld = 4, .evecs = c->phy}, .samples = c->sy, .n = 7};
    ParamSet ps;
    params_init(&ps);
    Tensor *in[1] = {rand_input(&ps, 4, 4, rng, 0)};
    check_op(&OP_FMAP_LOSS_SINKHORN, sinkhorn_loss, in, 1, c, TOL_DEFAULT, 0, "k=4, 9 and 7 samples, T=5");
    params_free(&ps);
    free(c);
}

// ---- every op given a NULL input: x is a valid (4, 4) tensor, one required input is NULL ----

static const double EV4[4] = {0, 1, 2, 3};
static const double EVECS16[16] = {0};
static const int COLS1[1] = {0};
static const real ROW_SCALE4[4] = {1, 1, 1, 1};
static int ID4_ROWPTR[5] = {0, 1, 2, 3, 4}, ID4_COLIND[4] = {0, 1, 2, 3};
static real ID4_VAL[4] = {1, 1, 1, 1};
static const CsrMatrix ID4 = {4, 4, 4, ID4_ROWPTR, ID4_COLIND, ID4_VAL};

static Tensor *null_matmul(Graph *g, Tensor *x) { return ag_matmul(g, x, NULL, 0, 0); }
static Tensor *null_add(Graph *g, Tensor *x) { return ag_add(g, NULL, x); }
static Tensor *null_sub(Graph *g, Tensor *x) { return ag_sub(g, x, NULL); }
static Tensor *null_mul(Graph *g, Tensor *x) { return ag_mul(g, NULL, x); }
static Tensor *null_add_bias(Graph *g, Tensor *x) { return ag_add_bias(g, x, NULL); }
static Tensor *null_scale(Graph *g, Tensor *x) { (void)x; return ag_scale(g, NULL, 2.0); }
static Tensor *null_relu(Graph *g, Tensor *x) { (void)x; return ag_relu(g, NULL); }
static Tensor *null_tanh(Graph *g, Tensor *x) { (void)x; return ag_tanh(g, NULL); }
static Tensor *null_exp(Graph *g, Tensor *x) { (void)x; return ag_exp(g, NULL); }
static Tensor *null_dropout(Graph *g, Tensor *x) { (void)x; return ag_dropout(g, NULL, 0.5); }
static Tensor *null_concat_cols(Graph *g, Tensor *x) {
    Tensor *xs[2] = {x, NULL};
    return ag_concat_cols(g, xs, 2);
}
static Tensor *null_slice_cols(Graph *g, Tensor *x) { (void)x; return ag_slice_cols(g, NULL, 0, 1); }
static Tensor *null_scale_rows(Graph *g, Tensor *x) { (void)x; return ag_scale_rows(g, NULL, ROW_SCALE4); }
static Tensor *null_spmm(Graph *g, Tensor *x) { (void)x; return ag_spmm(g, &ID4, NULL); }
static Tensor *null_sum(Graph *g, Tensor *x) { (void)x; return ag_sum(g, NULL); }
static Tensor *null_mean(Graph *g, Tensor *x) { (void)x; return ag_mean(g, NULL); }
static Tensor *null_sqnorm(Graph *g, Tensor *x) { (void)x; return ag_sqnorm(g, NULL); }
static Tensor *null_linear_fused(Graph *g, Tensor *x) {
    Linear l = {4, 4, x, NULL};
    Tensor *parts[1] = {NULL};
    return linear_forward_fused(g, &l, parts, 1, ACT_NONE, 0, NULL);
}
static Tensor *null_diffusion_spectral(Graph *g, Tensor *x) {
    Diffusion d = {4, x};
    ShapeCtx ctx = {0};
    return diffusion_forward(g, &d, &ctx, NULL);
}
static Tensor *null_gradient_features(Graph *g, Tensor *x) {
    GradientFeatures gf = {4, x, x};
    ShapeCtx ctx = {0};
    return gradient_features_forward(g, &gf, &ctx, NULL);
}
static Tensor *null_fmap_layer(Graph *g, Tensor *x) {
    return fmap_layer(g, x, NULL, EV4, EV4, fmap_layer_default_options());
}
static Tensor *null_bijectivity(Graph *g, Tensor *x) { return fmap_loss_bijectivity(g, x, NULL); }
static Tensor *null_orthogonality(Graph *g, Tensor *x) { return fmap_loss_orthogonality(g, NULL, x); }
static Tensor *null_laplacian(Graph *g, Tensor *x) { return fmap_loss_laplacian_commutativity(g, NULL, x, EV4, EV4, 0); }
static Tensor *null_descriptor(Graph *g, Tensor *x) { return fmap_loss_descriptor_commutativity(g, x, x, NULL, x); }
static Tensor *null_supervised(Graph *g, Tensor *x) { (void)x; return fmap_loss_supervised(g, NULL, EVECS16); }
static Tensor *null_multiplication_operators(Graph *g, Tensor *x) {
    (void)x;
    return fmap_multiplication_operators(g, NULL, EVECS16, 4, EV4, 4, COLS1, 1);
}
static Tensor *null_wtfm_layer(Graph *g, Tensor *x) {
    return wtfm_layer(g, NULL, x, EV4, EV4, wtfm_layer_default_options());
}
static Tensor *null_sinkhorn(Graph *g, Tensor *x) {
    (void)x;
    SinkhornShape s = {0};
    return fmap_loss_sinkhorn(g, NULL, &s, &s, 0.1, 3);
}
static Tensor *null_coupling(Graph *g, Tensor *x) {
    CouplingShape cs = {0};
    return fmap_loss_coupling(g, x, NULL, x, &cs, &cs, 0.5);
}

// ---- the table: one row per registered op ---------------------------------------------

typedef struct OpCheck {
    const OpDesc *op;
    void (*gradcheck)(Rng *rng);                   // its gradient checks (each counts in n_checks_run)
    Tensor *(*null_input)(Graph *g, Tensor *x);    // calls it with a required input NULL
} OpCheck;

static const OpCheck CHECKS[] = {
    {&OP_MATMUL, check_matmul, null_matmul},
    {&OP_ADD, check_add, null_add},
    {&OP_SUB, check_sub, null_sub},
    {&OP_MUL, check_mul, null_mul},
    {&OP_ADD_BIAS, check_add_bias, null_add_bias},
    {&OP_SCALE, check_scale, null_scale},
    {&OP_RELU, check_relu, null_relu},
    {&OP_TANH, check_tanh, null_tanh},
    {&OP_EXP, check_exp, null_exp},
    {&OP_DROPOUT, check_dropout, null_dropout},
    {&OP_CONCAT_COLS, check_concat_cols, null_concat_cols},
    {&OP_SLICE_COLS, check_slice_cols, null_slice_cols},
    {&OP_SCALE_ROWS, check_scale_rows, null_scale_rows},
    {&OP_SPMM, check_spmm, null_spmm},
    {&OP_SUM, check_sum, null_sum},
    {&OP_MEAN, check_mean, null_mean},
    {&OP_SQNORM, check_sqnorm, null_sqnorm},
    {&OP_LINEAR_FUSED, check_linear_fused, null_linear_fused},
    {&OP_DIFFUSION_SPECTRAL, check_diffusion_spectral, null_diffusion_spectral},
    {&OP_GRADIENT_FEATURES, check_gradient_features, null_gradient_features},
    {&OP_FMAP_LAYER, check_fmap_layer, null_fmap_layer},
    {&OP_FMAP_LOSS_BIJECTIVITY, check_fmap_loss_bijectivity, null_bijectivity},
    {&OP_FMAP_LOSS_ORTHOGONALITY, check_fmap_loss_orthogonality, null_orthogonality},
    {&OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY, check_fmap_loss_laplacian, null_laplacian},
    {&OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY, check_fmap_loss_descriptor, null_descriptor},
    {&OP_FMAP_LOSS_SUPERVISED, check_fmap_loss_supervised, null_supervised},
    {&OP_FMAP_MULTIPLICATION_OPERATORS, check_fmap_multiplication_operators, null_multiplication_operators},
    {&OP_FMAP_LOSS_COUPLING, check_fmap_loss_coupling, null_coupling},
    {&OP_WTFM_LAYER, check_wtfm_layer, null_wtfm_layer},
    {&OP_FMAP_LOSS_SINKHORN, check_fmap_loss_sinkhorn, null_sinkhorn},
};
#define N_CHECKS ((int)(sizeof CHECKS / sizeof CHECKS[0]))

static const OpCheck *check_of(const OpDesc *op) {
    for (int i = 0; i < N_CHECKS; i++)
        if (CHECKS[i].op == op) return &CHECKS[i];
    return NULL;
}

static void test_every_op_has_a_check(void **state) {
    (void)state;
    assert_true(op_registry_count() > 0);
    for (int k = 0; k < op_registry_count(); k++) {
        const OpDesc *op = op_registry_get(k);
        assert_non_null(op);
        if (!check_of(op))
            fail_msg("op '%s' is registered (src/learn/op_registry.c) but has no row in CHECKS[] of %s: "
                     "add its gradient check and its NULL-input call", op->name, __FILE__);
        // Names are unique, so errors and profiles name one op.
        for (int j = 0; j < k; j++)
            if (strcmp(op->name, op_registry_get(j)->name) == 0) fail_msg("two registered ops are named '%s'", op->name);
        assert_ptr_equal(op_registry_find(op->name), op);
    }
    // And no row checks an op the registry does not list.
    for (int i = 0; i < N_CHECKS; i++) {
        if (op_registry_find(CHECKS[i].op->name) != CHECKS[i].op)
            fail_msg("op '%s' has a check but is not in the registry (src/learn/op_registry.c)", CHECKS[i].op->name);
        assert_non_null(CHECKS[i].gradcheck);
        assert_non_null(CHECKS[i].null_input);
    }
    assert_null(op_registry_get(op_registry_count()));
    assert_null(op_registry_find("no such op"));
}

// Every op descriptor defined under src/ (a line "const OpDesc OP_<NAME> = {"<name>", ...")
// is in the registry, so an op cannot escape the checks above by not being listed.
// Returns the number of definitions found under dir.
static int scan_op_definitions(const char *dir) {
    DIR *d = opendir(dir);
    if (!d) fail_msg("cannot open %s (DFM_SOURCE_DIR should be the source tree)", dir);
    int found = 0;
    struct dirent *ent;
    while ((ent = readdir(d))) {
        if (ent->d_name[0] == '.') continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, ent->d_name);
        size_t len = strlen(ent->d_name);
        struct stat st;
        if (stat(path, &st) != 0) fail_msg("cannot stat %s", path);
        if (S_ISDIR(st.st_mode)) {
            found += scan_op_definitions(path);
            continue;
        }
        if (len < 3 || strcmp(ent->d_name + len - 2, ".c") != 0) continue;
        FILE *f = fopen(path, "r");
        assert_non_null(f);
        char line[1024];
        while (fgets(line, sizeof line, f)) {
            if (strncmp(line, "const OpDesc OP_", 16) != 0) continue;
            const char *q0 = strchr(line, '"'), *q1 = q0 ? strchr(q0 + 1, '"') : NULL;
            if (!q1) fail_msg("%s: an op descriptor without a quoted name: %s", path, line);
            char name[128];
            snprintf(name, sizeof name, "%.*s", (int)(q1 - q0 - 1), q0 + 1);
            if (!op_registry_find(name))
                fail_msg("%s defines op '%s', which is not in the registry (src/learn/op_registry.c)", path, name);
            found++;
        }
        fclose(f);
    }
    closedir(d);
    return found;
}

static void test_every_defined_op_is_registered(void **state) {
    (void)state;
    char src[4096];
    snprintf(src, sizeof src, "%s/src", test_source_dir());
    assert_int_equal(scan_op_definitions(src), op_registry_count());
}

static void test_op(void **state) {
    const OpCheck *c = *state;
    Rng rng;
    rng_seed(&rng, 1000 + (uint64_t)(c - CHECKS));
    int before = n_checks_run;
    c->gradcheck(&rng);
    assert_true(n_checks_run > before);  // each counted check had the op on its tape
}

// Every op, given a NULL input on a clean graph, returns NULL and says so in the sticky
// error, naming itself; the error then stays the first one.
static void test_null_input_is_an_error(void **state) {
    (void)state;
    for (int i = 0; i < N_CHECKS; i++) {
        const char *name = CHECKS[i].op->name;
        Graph g;
        graph_init(&g, 1 << 16, 1);
        Tensor *x = graph_zeros(&g, 4, 4, "x");
        assert_non_null(x);
        Tensor *y = CHECKS[i].null_input(&g, x);
        if (y) fail_msg("%s: a NULL input gave a result", name);
        if (!g.err.failed) fail_msg("%s: a NULL input returned NULL without recording an error", name);
        if (!strstr(g.err.msg, name) || !strstr(g.err.msg, "NULL"))
            fail_msg("%s: the error does not name the op and the NULL input: %s", name, g.err.msg);
        char first[sizeof g.err.msg];
        memcpy(first, g.err.msg, sizeof first);
        assert_null(CHECKS[i].null_input(&g, x));
        assert_string_equal(g.err.msg, first);
        graph_free(&g);
    }
}

// ---- the negative control and gradcheck itself ------------------------------------------

// y = x², with a correct backward and a deliberately wrong one (3x instead of 2x).
static void square_backward_ok(Graph *g, TapeEntry *e) {
    real *dx = graph_grad(g, e->in[0]);
    for (size_t i = 0; i < tensor_numel(e->out); i++)
        dx[i] += 2 * e->in[0]->data[i] * e->out->grad[i];
}
static void square_backward_wrong(Graph *g, TapeEntry *e) {
    real *dx = graph_grad(g, e->in[0]);
    for (size_t i = 0; i < tensor_numel(e->out); i++)
        dx[i] += 3 * e->in[0]->data[i] * e->out->grad[i];
}
static const OpDesc SQUARE_OK = {"square", square_backward_ok};
static const OpDesc SQUARE_WRONG = {"square_wrong", square_backward_wrong};

static Tensor *square_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    const OpDesc *op = ctx;
    Tensor *x = in[0];
    Tensor *y = graph_tensor(g, x->rows, x->cols, op->name);
    if (!y) return NULL;
    for (size_t i = 0; i < tensor_numel(x); i++) y->data[i] = x->data[i] * x->data[i];
    graph_record(g, op, y, in, 1);
    return ag_sum(g, ag_tanh(g, y));
}

static void test_negative_control_wrong_backward_is_detected(void **state) {
    (void)state;
    ParamSet ps;
    params_init(&ps);
    Rng rng;
    rng_seed(&rng, 3);
    Tensor *x = rand_input(&ps, 4, 5, &rng, 0.1);
    GradcheckResult r;
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(gradcheck(square_loss, &x, 1, (void *)&SQUARE_OK,
                               gradcheck_default_options(), &r, &err), 0);
    assert_int_equal(r.n_failed, 0);
    assert_int_equal(r.n_checked, 20);
    assert_int_equal(gradcheck(square_loss, &x, 1, (void *)&SQUARE_WRONG,
                               gradcheck_default_options(), &r, &err), 1);
    assert_int_equal(r.n_failed, 20);  // every entry is off by a factor 3/2
    assert_true(fabs(r.worst_analytic / r.worst_numeric - 1.5) < 1e-4);
    params_free(&ps);
}

static void test_gradcheck_sampling_and_errors(void **state) {
    (void)state;
    ParamSet ps;
    params_init(&ps);
    Rng rng;
    rng_seed(&rng, 4);
    Tensor *x = rand_input(&ps, 10, 10, &rng, 0.1);
    GradcheckOptions o = gradcheck_default_options();
    o.max_entries = 7;
    GradcheckResult r;
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(gradcheck(square_loss, &x, 1, (void *)&SQUARE_OK, o, &r, &err), 0);
    assert_int_equal(r.n_checked, 7);
    // An input without a gradient buffer is refused with a message, not a crash.
    Tensor bare = {.rows = 2, .cols = 2, .data = x->data};
    Tensor *pb = &bare;
    assert_int_equal(gradcheck(square_loss, &pb, 1, (void *)&SQUARE_OK, o, &r, &err), -1);
    assert_non_null(strstr(err.msg, "grad"));
    params_free(&ps);
}

// The same tensor as both inputs of an op (xᵀx, x x, x ⊙ x, x + x, x - x, [x, x]): both
// gradient contributions must add up.
static Tensor *aliased_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    (void)ctx;
    Tensor *x = in[0];
    Tensor *cat[2] = {x, x};
    Tensor *terms[7] = {ag_matmul(g, x, x, 1, 0), ag_matmul(g, x, x, 0, 0), ag_matmul(g, x, x, 0, 1),
                        ag_mul(g, x, x), ag_add(g, x, x), ag_sub(g, x, x),
                        ag_slice_cols(g, ag_concat_cols(g, cat, 2), 1, 6)};
    Tensor *s = ag_sqnorm(g, terms[0]);
    for (int k = 1; k < 7; k++) s = ag_add(g, s, ag_sqnorm(g, ag_tanh(g, terms[k])));
    return s;
}

static void test_aliased_inputs(void **state) {
    (void)state;
    ParamSet ps;
    params_init(&ps);
    Rng rng;
    rng_seed(&rng, 8);
    Tensor *x = rand_input(&ps, 5, 5, &rng, 0);
    GradcheckResult r;
    DfmError err;
    dfm_error_clear(&err);
    GradcheckOptions o = gradcheck_default_options();
    o.atol = 1e-6;
    int st = gradcheck(aliased_loss, &x, 1, NULL, o, &r, &err);
    if (st != 0)
        fail_msg("status %d (%s): %d of %d fail, analytic %.10g numeric %.10g", st, err.msg,
                 r.n_failed, r.n_checked, r.worst_analytic, r.worst_numeric);
    params_free(&ps);
}

int main(void) {
    struct CMUnitTest tests[N_CHECKS + 6];
    int n = 0;
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_every_op_has_a_check);
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_every_defined_op_is_registered);
    for (int k = 0; k < N_CHECKS; k++)
        tests[n++] = (struct CMUnitTest){CHECKS[k].op->name, test_op, NULL, NULL, (void *)&CHECKS[k]};
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_null_input_is_an_error);
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_negative_control_wrong_backward_is_detected);
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_gradcheck_sampling_and_errors);
    tests[n++] = (struct CMUnitTest)cmocka_unit_test(test_aliased_inputs);
    return _cmocka_run_group_tests("gradcheck_f64", tests, (size_t)n, NULL, NULL);
}
