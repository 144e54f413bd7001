#include "nn/spatial_gradient.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <string.h>
#include <immintrin.h>

#include "autograd/gemm_mt.h"
#include "autograd/ops.h"
#include "nn/fast_math.h"

int gradient_features_init(GradientFeatures *gf, ParamSet *ps, const char *prefix, int channels,
                           Rng *rng, DfmError *err) {
    memset(gf, 0, sizeof *gf);
    if (channels <= 0)
        return dfm_error_set(err, "gradient features %s: channels must be positive, got %d", prefix,
                             channels);
    char name[256];
    double bound = 1.0 / sqrt((double)channels);
    gf->channels = channels;
    snprintf(name, sizeof name, "%s.A_re", prefix);
    gf->A_re = params_add(ps, name, channels, channels);
    snprintf(name, sizeof name, "%s.A_im", prefix);
    gf->A_im = params_add(ps, name, channels, channels);
    if (!gf->A_re || !gf->A_im) return dfm_error_set(err, "gradient features %s: out of memory", prefix);
    params_init_uniform(gf->A_re, bound, rng);
    params_init_uniform(gf->A_im, bound, rng);
    return 0;
}

static Tensor *check(Graph *g, const char *op, const GradientFeatures *gf, const ShapeCtx *ctx,
                     Tensor *xd) {
    Tensor *in[3] = {xd, gf->A_re, gf->A_im};
    if (!graph_inputs_ok(g, op, in, 3)) return NULL;
    if (xd->rows != ctx->nv || xd->cols != gf->channels)
        return graph_fail(g, op, xd, gf->A_re, "x must be (V, C) with V the shape's vertices and C the layer's channels");
    return xd;
}

Tensor *gradient_features_forward_ref(Graph *g, const GradientFeatures *gf, const ShapeCtx *ctx,
                                      Tensor *xd) {
    if (!check(g, "gradient_features_ref", gf, ctx, xd)) return NULL;
    Tensor *gx = ag_spmm(g, &ctx->gradX, xd);  // (V, C)
    Tensor *gy = ag_spmm(g, &ctx->gradY, xd);  // (V, C)
    Tensor *bre = ag_sub(g, ag_matmul(g, gx, gf->A_re, 0, 0), ag_matmul(g, gy, gf->A_im, 0, 0));
    Tensor *bim = ag_add(g, ag_matmul(g, gy, gf->A_re, 0, 0), ag_matmul(g, gx, gf->A_im, 0, 0));
    return ag_tanh(g, ag_add(g, ag_mul(g, gx, bre), ag_mul(g, gy, bim)));
}

typedef struct GradFeatAux {
    const ShapeCtx *ctx;
    real *acat;  // (C, 2C) [A_re, A_im]
    real *S;     // (V, 4C) rows [g_x, g_y, b_re, b_im]; backward turns it into D in place
} GradFeatAux;

static void gradient_features_backward(Graph *g, TapeEntry *e);
const OpDesc OP_GRADIENT_FEATURES = {"gradient_features", gradient_features_backward};

// Channel block of the sparse passes: the accumulators of one block stay in registers
// while the row's entries stream by. GCC vector extensions make that explicit (with plain
// arrays GCC kept the accumulators on the stack, a store-to-load chain per entry that cost
// 2-3x). RV lanes per 32-byte vector; a block is two vectors.
typedef real rvec __attribute__((vector_size(32)));
#define RV_LANES ((int)(32 / sizeof(real)))
#define GF_BLOCK (2 * RV_LANES)

static inline rvec rv_load(const real *p) {
    rvec v;
    memcpy(&v, p, sizeof v);
    return v;
}
static inline void rv_store(real *p, rvec v) { memcpy(p, &v, sizeof v); }
static inline rvec rv_splat(real x) {
    rvec v;
    for (int l = 0; l < RV_LANES; l++) v[l] = x;
    return v;
}
// a b + c in one rounding (AVX2 FMA): half the arithmetic instructions of the sparse
// passes' multiply-adds (without it GCC keeps them separate, as ISO C asks).
static inline rvec rv_fma(rvec a, rvec b, rvec c) {
#if defined(__FMA__) && defined(DFM_REAL_DOUBLE)
    return (rvec)_mm256_fmadd_pd((__m256d)a, (__m256d)b, (__m256d)c);
#elif defined(__FMA__)
    return (rvec)_mm256_fmadd_ps((__m256)a, (__m256)b, (__m256)c);
#else
    return a * b + c;
#endif
}

// Row i of the forward sparse pass, channels [c0, c0 + nb): gathers x_d (V, C) and
// Y = [Y_re, Y_im] (V, 2C) over row i of the merged pattern; writes s_row (4C: row i of S,
// or a scratch row when nothing is recorded) and f_row (C: row i of the pre-tanh feature f).
static inline void gf_row_block(const GradPair *P, const real *X, const real *Y, int C, int i, int c0,
                                int nb, real *s_row, real *f_row) {
    size_t C2 = 2 * (size_t)C;
    real *si = s_row + c0, *fi = f_row + c0;
    if (nb == GF_BLOCK) {
        rvec ax0 = rv_splat(0), ax1 = ax0, ay0 = ax0, ay1 = ax0, ar0 = ax0, ar1 = ax0, ai0 = ax0,
             ai1 = ax0;
        for (int p = P->rowptr[i]; p < P->rowptr[i + 1]; p++) {
            const real *xj = X + (size_t)P->colind[p] * C + c0;
            const real *yj = Y + (size_t)P->colind[p] * C2 + c0;
            rvec wx = rv_splat(P->wx[p]), wy = rv_splat(P->wy[p]), nwy = rv_splat(-P->wy[p]);
            rvec x0 = rv_load(xj), x1 = rv_load(xj + RV_LANES);
            rvec r0 = rv_load(yj), r1 = rv_load(yj + RV_LANES);
            rvec m0 = rv_load(yj + C), m1 = rv_load(yj + C + RV_LANES);
            ax0 = rv_fma(wx, x0, ax0), ax1 = rv_fma(wx, x1, ax1);
            ay0 = rv_fma(wy, x0, ay0), ay1 = rv_fma(wy, x1, ay1);
            ar0 = rv_fma(nwy, m0, rv_fma(wx, r0, ar0)), ar1 = rv_fma(nwy, m1, rv_fma(wx, r1, ar1));
            ai0 = rv_fma(wx, m0, rv_fma(wy, r0, ai0)), ai1 = rv_fma(wx, m1, rv_fma(wy, r1, ai1));
        }
        rv_store(si, ax0), rv_store(si + RV_LANES, ax1);
        rv_store(si + C, ay0), rv_store(si + C + RV_LANES, ay1);
        rv_store(si + 2 * C, ar0), rv_store(si + 2 * C + RV_LANES, ar1);
        rv_store(si + 3 * C, ai0), rv_store(si + 3 * C + RV_LANES, ai1);
        rv_store(fi, ax0 * ar0 + ay0 * ai0);
        rv_store(fi + RV_LANES, ax1 * ar1 + ay1 * ai1);
        return;
    }
    real ax[GF_BLOCK] = {0}, ay[GF_BLOCK] = {0}, ar[GF_BLOCK] = {0}, ai[GF_BLOCK] = {0};
    for (int p = P->rowptr[i]; p < P->rowptr[i + 1]; p++) {
        const real *xj = X + (size_t)P->colind[p] * C + c0;
        const real *yj = Y + (size_t)P->colind[p] * C2 + c0;
        real wx = P->wx[p], wy = P->wy[p];
        for (int c = 0; c < nb; c++) {
            real x = xj[c], yr = yj[c], yi = yj[C + c];
            ax[c] += wx * x;
            ay[c] += wy * x;
            ar[c] += wx * yr - wy * yi;
            ai[c] += wy * yr + wx * yi;
        }
    }
    for (int c = 0; c < nb; c++) {
        si[c] = ax[c];
        si[C + c] = ay[c];
        si[2 * C + c] = ar[c];
        si[3 * C + c] = ai[c];
        fi[c] = ax[c] * ar[c] + ay[c] * ai[c];
    }
}

Tensor *gradient_features_forward(Graph *g, const GradientFeatures *gf, const ShapeCtx *ctx,
                                  Tensor *xd) {
    const char *op = "gradient_features";
    if (!check(g, op, gf, ctx, xd)) return NULL;
    int V = ctx->nv, C = gf->channels, C2 = 2 * C;
    size_t vc = (size_t)V * C;
    // S (V, 4C) is saved for the backward; when nothing is recorded (inference) no backward
    // will read it, so each thread writes its rows into one scratch row of 4C instead (the
    // feature f is the same: S is only written here).
    bool keep_s = g->record;
    int T = gemm_mt_threads((long)V * C2 * C, V, 64);
    Tensor *f = graph_tensor(g, V, C, op);                                    // (V, C)
    real *acat = arena_alloc(&g->arena, sizeof(real) * (size_t)C * C2);      // (C, 2C)
    real *S = keep_s ? arena_alloc(&g->arena, sizeof(real) * vc * 4) : NULL; // (V, 4C)
    GradFeatAux *aux = arena_alloc(&g->arena, sizeof *aux);
    if (!f || !acat || (keep_s && !S) || !aux) return graph_fail(g, op, xd, NULL, "out of memory");
    for (int i = 0; i < C; i++) {
        memcpy(acat + (size_t)i * C2, gf->A_re->data + (size_t)i * C, sizeof(real) * C);
        memcpy(acat + (size_t)i * C2 + C, gf->A_im->data + (size_t)i * C, sizeof(real) * C);
    }
    // Y = x_d [A_re, A_im] (V, 2C) is only needed here: scratch, given back at the end (as
    // the scratch rows of S when it is not kept: (T, 4C)).
    ArenaMark mark = arena_mark(&g->arena);
    real *Y = arena_alloc(&g->arena, sizeof(real) * vc * 2);  // (V, 2C)
    if (!keep_s) S = arena_alloc(&g->arena, sizeof(real) * (size_t)T * 4 * C);
    if (!Y || !S) return graph_fail(g, op, xd, NULL, "out of memory");
    const real *x = xd->data;
    const GradPair *P = &ctx->grad;
    real *fd = f->data;
    // One parallel region: each thread computes its block of rows of Y (a single-threaded
    // GEMM, gemm_mt.h), then after a barrier the sparse pass over the same rows (which
    // reads Y rows of any vertex). Vertex-major: each neighbour's rows of x_d and Y (C and
    // 2C contiguous) are read whole, which the hardware prefetcher follows; a
    // channel-block-major sweep (slices in L2) measured slower on FAUST_r's vertex order.
#pragma omp parallel num_threads(T)
    {
        int t = omp_get_thread_num(), nt = omp_get_num_threads();
        int i0 = gemm_mt_split(V, t, nt), i1 = gemm_mt_split(V, t + 1, nt);
        if (i1 > i0)
            real_gemm_1(0, 0, i1 - i0, C2, C, 1, x + (size_t)i0 * C, C, acat, C2, 0, Y + (size_t)i0 * C2, C2);
#pragma omp barrier
        for (int i = i0; i < i1; i++) {
            real *s_row = S + (keep_s ? (size_t)i : (size_t)t) * 4 * C;
            for (int c0 = 0; c0 < C; c0 += GF_BLOCK)
                gf_row_block(P, x, Y, C, i, c0, C - c0 < GF_BLOCK ? C - c0 : GF_BLOCK, s_row, fd + (size_t)i * C);
            real_tanh_inplace(fd + (size_t)i * C, C);
        }
    }
    arena_rewind(&g->arena, mark);
    Tensor *in[3] = {xd, gf->A_re, gf->A_im};
    TapeEntry *e = graph_record(g, &OP_GRADIENT_FEATURES, f, in, 3);
    if (e) {
        *aux = (GradFeatAux){ctx, acat, S};
        e->aux = aux;
    }
    return f;
}

// Row i of the transposed pass, channels [c0, c0 + nb): D = [dgx, dgy, dbre, dbim] (V, 4C)
// gathered over column i of gradX, gradY into dy (2C: row i of dY) and, stored (store)
// or added, dx (C: row i of the x_d gradient, or NULL).
static inline void gf_row_block_bwd(const GradPair *T, const real *D, int C, int i, int c0, int nb,
                                    real *dy, real *dx, bool store) {
    size_t C4 = 4 * (size_t)C;
    real *dyr = dy + c0, *dyi = dyr + C;
    if (nb == GF_BLOCK) {
        rvec ar0 = rv_splat(0), ar1 = ar0, ai0 = ar0, ai1 = ar0, ax0 = ar0, ax1 = ar0;
        for (int p = T->rowptr[i]; p < T->rowptr[i + 1]; p++) {
            const real *dj = D + (size_t)T->colind[p] * C4 + c0;
            rvec wx = rv_splat(T->wx[p]), wy = rv_splat(T->wy[p]), nwy = rv_splat(-T->wy[p]);
            rvec gx0 = rv_load(dj), gx1 = rv_load(dj + RV_LANES);
            rvec gy0 = rv_load(dj + C), gy1 = rv_load(dj + C + RV_LANES);
            rvec br0 = rv_load(dj + 2 * C), br1 = rv_load(dj + 2 * C + RV_LANES);
            rvec bi0 = rv_load(dj + 3 * C), bi1 = rv_load(dj + 3 * C + RV_LANES);
            ar0 = rv_fma(wy, bi0, rv_fma(wx, br0, ar0)), ar1 = rv_fma(wy, bi1, rv_fma(wx, br1, ar1));
            ai0 = rv_fma(nwy, br0, rv_fma(wx, bi0, ai0)), ai1 = rv_fma(nwy, br1, rv_fma(wx, bi1, ai1));
            ax0 = rv_fma(wy, gy0, rv_fma(wx, gx0, ax0)), ax1 = rv_fma(wy, gy1, rv_fma(wx, gx1, ax1));
        }
        rv_store(dyr, ar0), rv_store(dyr + RV_LANES, ar1);
        rv_store(dyi, ai0), rv_store(dyi + RV_LANES, ai1);
        if (dx) {
            real *d = dx + c0;
            if (store) {
                rv_store(d, ax0);
                rv_store(d + RV_LANES, ax1);
            } else {
                rv_store(d, rv_load(d) + ax0);
                rv_store(d + RV_LANES, rv_load(d + RV_LANES) + ax1);
            }
        }
        return;
    }
    real ar[GF_BLOCK] = {0}, ai[GF_BLOCK] = {0}, ax[GF_BLOCK] = {0};
    for (int p = T->rowptr[i]; p < T->rowptr[i + 1]; p++) {
        const real *dj = D + (size_t)T->colind[p] * C4 + c0;
        real wx = T->wx[p], wy = T->wy[p];
        for (int c = 0; c < nb; c++) {
            real dgx = dj[c], dgy = dj[C + c], dbr = dj[2 * C + c], dbi = dj[3 * C + c];
            ar[c] += wx * dbr + wy * dbi;
            ai[c] += wx * dbi - wy * dbr;
            ax[c] += wx * dgx + wy * dgy;
        }
    }
    for (int c = 0; c < nb; c++) {
        dyr[c] = ar[c];
        dyi[c] = ai[c];
    }
    if (dx)
        for (int c = 0; c < nb; c++) dx[c0 + c] = store ? ax[c] : dx[c0 + c] + ax[c];
}

// Rows per chunk of the backward's transposed pass: the chunk's dY (chunk, 2C) stays in
// cache for the two GEMMs that consume it.
#define GF_CHUNK 256

static void gradient_features_backward(Graph *g, TapeEntry *e) {
    const GradFeatAux *a = e->aux;
    const ShapeCtx *ctx = a->ctx;
    Tensor *xd = e->in[0], *Are = e->in[1], *Aim = e->in[2], *f = e->out;
    int V = ctx->nv, C = f->cols, C2 = 2 * C;
    size_t c2c = (size_t)C * C2;
    real *dre = Are->requires_grad ? graph_grad(g, Are) : NULL;  // (C, C)
    real *dim = Aim->requires_grad ? graph_grad(g, Aim) : NULL;  // (C, C)
    bool store = false;
    real *dxd = xd->requires_grad ? graph_grad_store(g, xd, &store) : NULL;  // (V, C)
    int T = gemm_mt_threads(2L * V * C2 * C, V, 64);
    real *dyc = arena_alloc(&g->arena, sizeof(real) * (size_t)T * GF_CHUNK * C2);    // (T, chunk, 2C)
    real *pdA = dre || dim ? arena_alloc(&g->arena, sizeof(real) * (size_t)T * c2c) : NULL;  // (T, C, 2C)
    if (g->err.failed || !dyc || ((dre || dim) && !pdA)) {
        graph_fail(g, "gradient_features backward", f, NULL, "out of memory");
        return;
    }
    // One parallel region, each thread on its block of rows:
    // 1. D = [dgx, dgy, dbre, dbim] = ds [b_re, b_im, g_x, g_y] (V, 4C), ds = df (1 − f²),
    //    written over the saved S (backward runs once);
    // 2. after a barrier (the pass gathers D rows of any vertex), chunk by chunk: dY of
    //    the chunk (its rows of [gradXᵀ dbre + gradYᵀ dbim, gradXᵀ dbim − gradYᵀ dbre]) and
    //    the x_d gradient's sparse part gradXᵀ dgx + gradYᵀ dgy, over the transposed
    //    pattern (no scatter); then the chunk's dx_d += dY [A_re, A_im]ᵀ and its share of
    //    [dA_re, dA_im] = x_dᵀ dY (per-thread partials, added in thread order after).
    real *D = a->S;
    const real *df = f->grad, *fd = f->data, *x = xd->data;
    const GradPair *P = &ctx->gradT;
    int used = T;
#pragma omp parallel num_threads(T)
    {
        int t = omp_get_thread_num(), nt = omp_get_num_threads();
        if (t == 0) used = nt;
        int i0 = gemm_mt_split(V, t, nt), i1 = gemm_mt_split(V, t + 1, nt);
        for (int i = i0; i < i1; i++) {
            size_t o = (size_t)i * C;
            real *Di = D + 4 * o;
            for (int c = 0; c < C; c++) {
                real ds = df[o + c] * (1 - fd[o + c] * fd[o + c]);
                real gx = Di[c], gy = Di[C + c], bre = Di[2 * C + c], bim = Di[3 * C + c];
                Di[c] = ds * bre;
                Di[C + c] = ds * bim;
                Di[2 * C + c] = ds * gx;
                Di[3 * C + c] = ds * gy;
            }
        }
#pragma omp barrier
        real *dY = dyc + (size_t)t * GF_CHUNK * C2;  // (chunk, 2C)
        real *dAt = pdA ? pdA + (size_t)t * c2c : NULL;
        int first = 1;
        for (int c0 = i0; c0 < i1; c0 += GF_CHUNK) {
            int m = i1 - c0 < GF_CHUNK ? i1 - c0 : GF_CHUNK;
            for (int i = c0; i < c0 + m; i++)
                for (int b0 = 0; b0 < C; b0 += GF_BLOCK)
                    gf_row_block_bwd(P, D, C, i, b0, C - b0 < GF_BLOCK ? C - b0 : GF_BLOCK,
                                     dY + (size_t)(i - c0) * C2, dxd ? dxd + (size_t)i * C : NULL, store);
            if (dAt)
                real_gemm_1(1, 0, C, C2, m, 1, x + (size_t)c0 * C, C, dY, C2, first ? 0 : 1, dAt, C2);
            if (dxd)
                real_gemm_1(0, 1, m, C, C2, 1, dY, C2, a->acat, C2, 1, dxd + (size_t)c0 * C, C);
            first = 0;
        }
    }
    if (pdA)
        for (int t = 0; t < used; t++) {
            if (gemm_mt_split(V, t, used) >= gemm_mt_split(V, t + 1, used)) continue;  // empty block
            const real *dA = pdA + (size_t)t * c2c;
            for (int i = 0; i < C; i++)
                for (int j = 0; j < C; j++) {
                    if (dre) dre[(size_t)i * C + j] += dA[(size_t)i * C2 + j];
                    if (dim) dim[(size_t)i * C + j] += dA[(size_t)i * C2 + C + j];
                }
        }
}
