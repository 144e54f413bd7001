// The WTFM layer op (wtfm_layer.h, which has the derivation): the wavelet kernels of the
// pair, then the plain layer's double kernels (fmap_solve.h) with the kernels applied.
#include "fmap/ops/wtfm_layer.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/arena.h"
#include "fmap/fmap_solve.h"
#include "fmap/wavelet.h"

// What backward needs, in the graph arena.
typedef struct WtfmSaved {
    int kx, ky, p;
    int threads;
    WtfmSolve solve;
    double *a, *b;     // (kx, P), (ky, P) in double
    double *c;         // (ky, kx) paper: the plain map C_0; lstsq: C
    double *factors;   // (ky, kx, kx) Cholesky factors of the row systems
    double *kyx;       // (ky, kx) K_yx
    double *kxx;       // (kx, kx) K_xx (lstsq only)
    double *inv_dx;    // (kx) 1 / d_x (paper only)
} WtfmSaved;

static void wtfm_layer_backward(Graph *g, TapeEntry *e);
const OpDesc OP_WTFM_LAYER = {"wtfm_layer", wtfm_layer_backward};

const char *wtfm_solve_name(WtfmSolve s) {
    switch (s) {
    case WTFM_SOLVE_PAPER: return "paper";
    case WTFM_SOLVE_LSTSQ: return "lstsq";
    }
    return "?";
}

WtfmLayerOptions wtfm_layer_default_options(void) {
    WtfmLayerOptions o = {.fm = fmap_layer_default_options(), .n_scales = 5, .solve = WTFM_SOLVE_PAPER};
    o.fm.mu = 0.0;
    return o;
}

static double *to_double(Graph *g, const real *src, int rows, int cols, int ld) {
    double *d = arena_alloc(&g->arena, sizeof(double) * (size_t)rows * cols);
    if (!d) return NULL;
    for (int r = 0; r < rows; r++)
        for (int c = 0; c < cols; c++) d[(size_t)r * cols + c] = (double)src[(size_t)r * ld + c];
    return d;
}

static int all_finite(const double *x, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static double max_of(const double *ev, int k) {
    double m = ev[0];
    for (int i = 1; i < k; i++) m = ev[i] > m ? ev[i] : m;
    return m;
}

Tensor *wtfm_layer(Graph *g, Tensor *a, Tensor *b, const double *evals_x, const double *evals_y,
                   WtfmLayerOptions opt) {
    const char *name = OP_WTFM_LAYER.name;
    Tensor *req[2] = {a, b};
    if (!graph_inputs_ok(g, name, req, 2)) return NULL;
    char msg[400];
    if (a->cols != b->cols) return graph_fail(g, name, a, b, "A and B need the same number of columns P");
    if (!evals_x || !evals_y) return graph_fail(g, name, a, b, "eigenvalues are NULL");
    int kx = a->rows, ky = b->rows, p = a->cols, nf = opt.n_scales;
    const FmapLayerOptions *fo = &opt.fm;
    if (fo->k < 0 || (fo->k > 0 && (fo->k > kx || fo->k > ky))) {
        snprintf(msg, sizeof msg, "k=%d must be in [1, min(rows of A, rows of B)] (or 0 = all rows)", fo->k);
        return graph_fail(g, name, a, b, msg);
    }
    if (fo->k > 0) kx = ky = fo->k;
    if (!(fo->mu >= 0.0) || !isfinite(fo->mu)) {
        snprintf(msg, sizeof msg, "mu=%g must be finite and >= 0", fo->mu);
        return graph_fail(g, name, a, b, msg);
    }
    if (fo->mask != FMAP_MASK_LAPLACIAN && fo->mask != FMAP_MASK_RESOLVENT) {
        snprintf(msg, sizeof msg, "unknown mask kind %d", (int)fo->mask);
        return graph_fail(g, name, a, b, msg);
    }
    if (opt.solve != WTFM_SOLVE_PAPER && opt.solve != WTFM_SOLVE_LSTSQ) {
        snprintf(msg, sizeof msg, "unknown solve %d (paper or lstsq)", (int)opt.solve);
        return graph_fail(g, name, a, b, msg);
    }
    if (nf < 1 || nf > FMAP_WAVELET_MAX_SCALES) {
        snprintf(msg, sizeof msg, "%d wavelet scales; use 1 to %d (fmap.wtfm_scales)", nf, FMAP_WAVELET_MAX_SCALES);
        return graph_fail(g, name, a, b, msg);
    }
    if (!all_finite(evals_x, (size_t)kx) || !all_finite(evals_y, (size_t)ky))
        return graph_fail(g, name, a, b, "an eigenvalue is NaN or Inf");
    // Each shape's bands relative to its own largest eigenvalue used, λ_k for ascending
    // eigenvalues (the authors' choice).
    double lmax_x = max_of(evals_x, kx), lmax_y = max_of(evals_y, ky);
    if (!(lmax_x > 0.0) || !(lmax_y > 0.0)) {
        snprintf(msg, sizeof msg,
                 "the largest eigenvalue used is %g (x) / %g (y): a zero spectrum has no wavelet bands", lmax_x,
                 lmax_y);
        return graph_fail(g, name, a, b, msg);
    }
    double gamma = fo->gamma > 0.0 ? fo->gamma : 0.5;

    Arena *ar = &g->arena;
    WtfmSaved *sv = arena_calloc(ar, sizeof *sv);
    double *mask = arena_alloc(ar, sizeof(double) * (size_t)ky * kx);                // (ky, kx)
    double *gx = arena_alloc(ar, sizeof(double) * (size_t)nf * kx);                  // (nf, kx)
    double *gy = arena_alloc(ar, sizeof(double) * (size_t)nf * ky);                  // (nf, ky)
    Tensor *out = graph_tensor(g, ky, kx, name);
    if (!sv || !mask || !gx || !gy || !out) return graph_fail(g, name, a, b, "out of memory");
    sv->kx = kx, sv->ky = ky, sv->p = p, sv->solve = opt.solve;
    sv->threads = fo->threads < 0 ? 0 : fo->threads;
    sv->a = to_double(g, a->data, kx, p, a->cols);
    sv->b = to_double(g, b->data, ky, p, b->cols);
    sv->c = arena_alloc(ar, sizeof(double) * (size_t)ky * kx);
    sv->factors = arena_alloc(ar, sizeof(double) * (size_t)ky * kx * (size_t)kx);
    sv->kyx = arena_alloc(ar, sizeof(double) * (size_t)ky * kx);
    if (!sv->a || !sv->b || !sv->c || !sv->factors || !sv->kyx) return graph_fail(g, name, a, b, "out of memory");
    if (!all_finite(sv->a, (size_t)kx * p) || !all_finite(sv->b, (size_t)ky * p))
        return graph_fail(g, name, a, b, "A or B contains NaN or Inf (the features diverged upstream)");

    DfmError ferr;
    dfm_error_clear(&ferr);
    if (fmap_wavelet_filters(gx, evals_x, kx, lmax_x, nf, &ferr) ||
        fmap_wavelet_filters(gy, evals_y, ky, lmax_y, nf, &ferr))
        return graph_fail(g, name, a, b, ferr.msg);
    fmap_wavelet_kernel(sv->kyx, gx, kx, gy, ky, nf);
    if (opt.solve == WTFM_SOLVE_LSTSQ) {
        sv->kxx = arena_alloc(ar, sizeof(double) * (size_t)kx * kx);
        if (!sv->kxx) return graph_fail(g, name, a, b, "out of memory");
        fmap_wavelet_kernel(sv->kxx, gx, kx, gx, kx, nf);
    } else {
        sv->inv_dx = arena_alloc(ar, sizeof(double) * (size_t)kx);
        if (!sv->inv_dx) return graph_fail(g, name, a, b, "out of memory");
        for (int j = 0; j < kx; j++) {
            double d = 0.0;
            for (int s = 0; s < nf; s++) d += gx[(size_t)s * kx + j] * gx[(size_t)s * kx + j];
            if (!(d > 1e-12)) {  // cannot happen for λ in [0, λ_max]: the frame is Parseval there
                snprintf(msg, sizeof msg, "the filter bank vanishes at eigenvalue %d (%g) of x", j, evals_x[j]);
                return graph_fail(g, name, a, b, msg);
            }
            sv->inv_dx[j] = 1.0 / d;
        }
    }

    fmap_mask_build(mask, fo->mask, evals_x, evals_y, kx, ky, gamma);
    int bad = -1;
    int rc = fmap_solve_rows_filtered(sv->c, sv->factors, sv->a, p, sv->b, p, sv->kxx,
                                      opt.solve == WTFM_SOLVE_LSTSQ ? sv->kyx : NULL, mask, fo->mu, kx, ky, p,
                                      sv->threads, &bad);
    if (rc != 0) {
        if (bad < 0) return graph_fail(g, name, a, b, "out of memory");
        snprintf(msg, sizeof msg,
                 "system for row %d of C (0-based) is not positive definite (k=%d, P=%d, mu=%g, mask %s, solve %s, "
                 "%d scales); the features may be degenerate (rank of A < k): use more or more varied features, "
                 "or mu > 0",
                 bad, kx, p, fo->mu, fmap_mask_name(fo->mask), wtfm_solve_name(opt.solve), nf);
        return graph_fail(g, name, a, b, msg);
    }
    for (int i = 0; i < ky; i++)
        for (int j = 0; j < kx; j++) {
            size_t e = (size_t)i * kx + j;
            double v = opt.solve == WTFM_SOLVE_LSTSQ ? sv->c[e] : sv->c[e] * sv->kyx[e] * sv->inv_dx[j];
            out->data[e] = (real)v;
        }
    Tensor *ins[2] = {a, b};
    TapeEntry *te = graph_record(g, &OP_WTFM_LAYER, out, ins, 2);
    if (te) te->aux = sv;
    return out;
}

static void wtfm_layer_backward(Graph *g, TapeEntry *e) {
    const WtfmSaved *sv = e->aux;
    Tensor *a = e->in[0], *b = e->in[1];
    int kx = sv->kx, ky = sv->ky, p = sv->p;
    double *gc = arena_alloc(&g->arena, sizeof(double) * (size_t)ky * kx);  // (ky, kx)
    double *ga = a->requires_grad ? arena_calloc(&g->arena, sizeof(double) * (size_t)kx * p) : NULL;
    double *gb = b->requires_grad ? arena_calloc(&g->arena, sizeof(double) * (size_t)ky * p) : NULL;
    if (!gc || (a->requires_grad && !ga) || (b->requires_grad && !gb)) {
        graph_fail(g, "wtfm_layer backward", a, b, "out of memory");
        return;
    }
    int rc;
    if (sv->solve == WTFM_SOLVE_LSTSQ) {
        for (size_t i = 0; i < (size_t)ky * kx; i++) gc[i] = (double)e->out->grad[i];
        rc = fmap_solve_rows_filtered_backward(ga, p, gb, p, sv->factors, sv->a, p, sv->b, p, sv->kxx, sv->kyx, sv->c,
                                               gc, kx, ky, p, sv->threads);
    } else {
        // C = (C_0 ∘ K_yx) ⊘ d_x, so ∂ℓ/∂C_0 = (∂ℓ/∂C ∘ K_yx) ⊘ d_x.
        for (int i = 0; i < ky; i++)
            for (int j = 0; j < kx; j++) {
                size_t q = (size_t)i * kx + j;
                gc[q] = (double)e->out->grad[q] * sv->kyx[q] * sv->inv_dx[j];
            }
        rc = fmap_solve_rows_backward(ga, p, gb, p, sv->factors, sv->a, p, sv->b, p, sv->c, gc, kx, ky, p,
                                      sv->threads);
    }
    if (rc != 0) {
        graph_fail(g, "wtfm_layer backward", a, b, "out of memory");
        return;
    }
    // Only the first kx (ky) rows took part; the gradient of the rest is zero.
    if (ga) {
        real *d = graph_grad(g, a);
        for (int r = 0; r < kx; r++)
            for (int c = 0; c < p; c++) d[(size_t)r * a->cols + c] += (real)ga[(size_t)r * p + c];
    }
    if (gb) {
        real *d = graph_grad(g, b);
        for (int r = 0; r < ky; r++)
            for (int c = 0; c < p; c++) d[(size_t)r * b->cols + c] += (real)gb[(size_t)r * p + c];
    }
}

int wtfm_layer_both(Graph *g, Tensor *a, Tensor *b, const double *evals_x, const double *evals_y,
                    WtfmLayerOptions opt, Tensor **cxy, Tensor **cyx) {
    if (cxy) *cxy = wtfm_layer(g, a, b, evals_x, evals_y, opt);
    if (cyx) *cyx = wtfm_layer(g, b, a, evals_y, evals_x, opt);
    if (g->err.failed || (cxy && !*cxy) || (cyx && !*cyx)) return -1;
    return 0;
}
