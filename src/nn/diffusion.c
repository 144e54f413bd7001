#include "nn/diffusion.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "autograd/gemm_mt.h"
#include "autograd/ops.h"

int diffusion_init(Diffusion *d, ParamSet *ps, const char *prefix, int channels, DfmError *err) {
    memset(d, 0, sizeof *d);
    if (channels <= 0)
        return dfm_error_set(err, "diffusion %s: channels must be positive, got %d", prefix, channels);
    char name[256];
    snprintf(name, sizeof name, "%s.time", prefix);
    d->channels = channels;
    d->time = params_add(ps, name, 1, channels);  // zero-initialised, as the reference
    if (!d->time) return dfm_error_set(err, "diffusion %s: out of memory", prefix);
    return 0;
}

void diffusion_clamp_time(Diffusion *d) {
    real *t = d->time->data;
    for (int c = 0; c < d->channels; c++)
        if (!(t[c] >= (real)DIFFUSION_MIN_TIME)) t[c] = (real)DIFFUSION_MIN_TIME;
}

static Tensor *check(Graph *g, const char *op, const Diffusion *d, const ShapeCtx *ctx, Tensor *x) {
    if (!g || g->err.failed || !x) return NULL;
    if (x->rows != ctx->nv || x->cols != d->channels)
        return graph_fail(g, op, x, d->time, "x must be (V, C) with V the shape's vertices and C the layer's channels");
    return x;
}

Tensor *diffusion_forward_ref(Graph *g, const Diffusion *d, const ShapeCtx *ctx, Tensor *x) {
    if (!check(g, "diffusion_ref", d, ctx, x)) return NULL;
    int V = ctx->nv, K = ctx->k;
    Tensor *phi = graph_const(g, V, K, ctx->evecs);    // (V, K)
    Tensor *lam = graph_const(g, K, 1, ctx->evals);    // (K, 1)
    Tensor *mx = ag_scale_rows(g, x, ctx->mass);       // (V, C)
    Tensor *xs = ag_matmul(g, phi, mx, 1, 0);          // (K, C)
    Tensor *lt = ag_matmul(g, lam, d->time, 0, 0);     // (K, C) λ_k t_c
    Tensor *coef = ag_exp(g, ag_scale(g, lt, -1.0));   // (K, C)
    Tensor *xsd = ag_mul(g, coef, xs);                 // (K, C)
    return ag_matmul(g, phi, xsd, 0, 0);               // (V, C)
}

typedef struct DiffusionAux {
    const ShapeCtx *ctx;
    real *xs;    // (K, C) x̂
    real *coef;  // (K, C) exp(−λ t)
} DiffusionAux;

static void diffusion_backward(Graph *g, TapeEntry *e);
static const CustomOp DIFFUSION_OP = {"diffusion_spectral", diffusion_backward};

Tensor *diffusion_forward(Graph *g, const Diffusion *d, const ShapeCtx *ctx, Tensor *x) {
    const char *op = "diffusion_spectral";
    if (!check(g, op, d, ctx, x)) return NULL;
    int V = ctx->nv, K = ctx->k, C = d->channels;
    Tensor *y = graph_tensor(g, V, C, op);                                // (V, C)
    real *xs = arena_alloc(&g->arena, sizeof(real) * (size_t)K * C);     // (K, C)
    real *coef = arena_alloc(&g->arena, sizeof(real) * (size_t)K * C);   // (K, C)
    real *xsd = arena_alloc(&g->arena, sizeof(real) * (size_t)K * C);    // (K, C)
    if (!y || !xs || !coef || !xsd) return graph_fail(g, op, x, NULL, "out of memory");
    real_gemm_mt(1, 0, K, C, V, 1, ctx->evecs_mass, K, x->data, C,
              0, xs, C);
    const real *t = d->time->data;
    for (int k = 0; k < K; k++)
        for (int c = 0; c < C; c++) {
            size_t o = (size_t)k * C + c;
            coef[o] = (real)exp(-(double)ctx->evals[k] * (double)t[c]);
            xsd[o] = coef[o] * xs[o];
        }
    real_gemm_mt(0, 0, V, C, K, 1, ctx->evecs, K, xsd, C, 0,
              y->data, C);
    y->requires_grad = x->requires_grad || d->time->requires_grad;
    Tensor *in[2] = {x, d->time};
    TapeEntry *e = graph_record_custom(g, &DIFFUSION_OP, y, in, 2);
    if (e) {
        DiffusionAux *aux = arena_alloc(&g->arena, sizeof *aux);
        if (!aux) return graph_fail(g, op, y, NULL, "out of memory");
        *aux = (DiffusionAux){ctx, xs, coef};
        e->aux = aux;
    }
    return y;
}

static void diffusion_backward(Graph *g, TapeEntry *e) {
    const DiffusionAux *a = e->aux;
    const ShapeCtx *ctx = a->ctx;
    Tensor *x = e->in[0], *t = e->in[1], *y = e->out;
    int V = ctx->nv, K = ctx->k, C = y->cols;
    real *dxsd = arena_alloc(&g->arena, sizeof(real) * (size_t)K * C);  // (K, C)
    if (!dxsd) {
        graph_fail(g, "diffusion_spectral backward", y, NULL, "out of memory");
        return;
    }
    real_gemm_mt(1, 0, K, C, V, 1, ctx->evecs, K, y->grad, C, 0,
              dxsd, C);
    if (t->requires_grad) {
        real *dt = graph_grad(g, t);
        if (!dt) return;  // out of memory: g->err is set
        for (int c = 0; c < C; c++) {
            double acc = 0;
            for (int k = 0; k < K; k++) {
                size_t o = (size_t)k * C + c;
                acc -= (double)ctx->evals[k] * a->coef[o] * a->xs[o] * dxsd[o];
            }
            dt[c] += (real)acc;
        }
    }
    bool store = false;
    real *dx = x->requires_grad ? graph_grad_store(g, x, &store) : NULL;
    if (dx) {
        for (size_t o = 0; o < (size_t)K * C; o++) dxsd[o] *= a->coef[o];
        real_gemm_mt(0, 0, V, C, K, 1, ctx->evecs_mass, K, dxsd, C,
                  store ? 0 : 1, dx, C);
    }
}
