// SURFMNet and supervised functional-map losses as fused autograd ops (see losses.h).
// Every forward computes in double and saves the residuals its backward needs in the
// graph arena; every backward multiplies by the upstream scalar gradient and accumulates.
#include "fmap/ops/losses.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "autograd/ops.h"
#include "core/arena.h"

// ---- helpers ---------------------------------------------------------------------------

typedef struct LossSaved {
    int k, n;        // map size, number of descriptors (desc term)
    double *d[6];    // op-specific double buffers
} LossSaved;

static double *dup_double(Graph *g, const Tensor *t) {
    size_t n = tensor_numel(t);
    double *d = arena_alloc(&g->arena, sizeof(double) * n);
    if (d)
        for (size_t i = 0; i < n; i++) d[i] = (double)t->data[i];
    return d;
}

static double *alloc_double(Graph *g, size_t n) { return arena_alloc(&g->arena, sizeof(double) * n); }

// c = alpha op(a) op(b) + beta c, all (k, k) row-major.
static void mm(double *c, const double *a, int ta, const double *b, int tb, double alpha, double beta,
               int k) {
    cblas_dgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, k, k, k,
                alpha, a, k, b, k, beta, c, k);
}

static double sqsum(const double *x, size_t n) {
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += x[i] * x[i];
    return s;
}

static void sub_identity(double *x, int k) {
    for (int i = 0; i < k; i++) x[(size_t)i * k + i] -= 1.0;
}

// grad(t) += s * d (double), if t takes part in backward.
static void accum(Graph *g, Tensor *t, const double *d, double s) {
    if (!t || !t->requires_grad) return;
    real *gr = graph_grad(g, t);
    if (!gr) return;
    size_t n = tensor_numel(t);
    for (size_t i = 0; i < n; i++) gr[i] += (real)(s * d[i]);
}

static int is_square(const Tensor *t) { return t && t->rows == t->cols; }

// Wraps a computed loss value into a recorded (1, 1) tensor.
static Tensor *finish_scalar(Graph *g, const OpDesc *op, double value, Tensor *const *ins, int n_in,
                             LossSaved *sv) {
    if (!isfinite(value)) {
        char msg[200];
        snprintf(msg, sizeof msg, "loss is %g: an input map contains NaN/Inf or is huge", value);
        return graph_fail(g, op->name, ins[0], n_in > 1 ? ins[1] : NULL, msg);
    }
    Tensor *out = graph_tensor(g, 1, 1, op->name);
    if (!out) return NULL;
    out->data[0] = (real)value;
    out->requires_grad = false;
    for (int i = 0; i < n_in; i++)
        if (ins[i] && ins[i]->requires_grad) out->requires_grad = true;
    TapeEntry *e = graph_record(g, op, out, ins, n_in);
    if (e) e->aux = sv;
    return out;
}

static LossSaved *new_saved(Graph *g, int k, int n) {
    LossSaved *sv = arena_calloc(&g->arena, sizeof *sv);
    if (sv) {
        sv->k = k;
        sv->n = n;
    }
    return sv;
}

// ---- bijectivity -----------------------------------------------------------------------
// L = ‖E1‖² + ‖E2‖², E1 = C_xy C_yx − I, E2 = C_yx C_xy − I.
// dL = 2⟨E1, dC_xy C_yx + C_xy dC_yx⟩ + 2⟨E2, dC_yx C_xy + C_yx dC_xy⟩, so
// ∂L/∂C_xy = 2 (E1 C_yxᵀ + C_yxᵀ E2),  ∂L/∂C_yx = 2 (C_xyᵀ E1 + E2 C_xyᵀ).

static void bij_backward(Graph *g, TapeEntry *e) {
    const LossSaved *sv = e->aux;
    int k = sv->k;
    double s = (double)e->out->grad[0];
    const double *cxy = sv->d[0], *cyx = sv->d[1], *e1 = sv->d[2], *e2 = sv->d[3];
    double *t = alloc_double(g, (size_t)k * k);  // (k, k)
    if (!t) {
        graph_fail(g, "fmap_loss_bijectivity backward", e->in[0], e->in[1], "out of memory");
        return;
    }
    mm(t, e1, 0, cyx, 1, 2.0, 0.0, k);
    mm(t, cyx, 1, e2, 0, 2.0, 1.0, k);
    accum(g, e->in[0], t, s);
    mm(t, cxy, 1, e1, 0, 2.0, 0.0, k);
    mm(t, e2, 0, cxy, 1, 2.0, 1.0, k);
    accum(g, e->in[1], t, s);
}
const OpDesc OP_FMAP_LOSS_BIJECTIVITY = {"fmap_loss_bijectivity", bij_backward};

Tensor *fmap_loss_bijectivity(Graph *g, Tensor *cxy, Tensor *cyx) {
    const char *name = OP_FMAP_LOSS_BIJECTIVITY.name;
    Tensor *req[2] = {cxy, cyx};
    if (!graph_inputs_ok(g, name, req, 2)) return NULL;
    if (!is_square(cxy) || !is_square(cyx) || cxy->rows != cyx->rows)
        return graph_fail(g, name, cxy, cyx, "C_xy and C_yx must be square with the same k");
    int k = cxy->rows;
    size_t kk = (size_t)k * k;
    LossSaved *sv = new_saved(g, k, 0);
    if (!sv) return graph_fail(g, name, cxy, cyx, "out of memory");
    sv->d[0] = dup_double(g, cxy);
    sv->d[1] = dup_double(g, cyx);
    sv->d[2] = alloc_double(g, kk);
    sv->d[3] = alloc_double(g, kk);
    for (int i = 0; i < 4; i++)
        if (!sv->d[i]) return graph_fail(g, name, cxy, cyx, "out of memory");
    mm(sv->d[2], sv->d[0], 0, sv->d[1], 0, 1.0, 0.0, k);
    mm(sv->d[3], sv->d[1], 0, sv->d[0], 0, 1.0, 0.0, k);
    sub_identity(sv->d[2], k);
    sub_identity(sv->d[3], k);
    double v = sqsum(sv->d[2], kk) + sqsum(sv->d[3], kk);
    Tensor *ins[2] = {cxy, cyx};
    return finish_scalar(g, &OP_FMAP_LOSS_BIJECTIVITY, v, ins, 2, sv);
}

// ---- orthogonality ---------------------------------------------------------------------
// L = ‖E‖², E = CᵀC − I (symmetric): dL = 2⟨E, dCᵀC + CᵀdC⟩ = 4⟨C E, dC⟩, ∂L/∂C = 4 C E.

static void orth_backward(Graph *g, TapeEntry *e) {
    const LossSaved *sv = e->aux;
    int k = sv->k;
    double s = (double)e->out->grad[0];
    double *t = alloc_double(g, (size_t)k * k);
    if (!t) {
        graph_fail(g, "fmap_loss_orthogonality backward", e->in[0], NULL, "out of memory");
        return;
    }
    for (int m = 0; m < e->n_in; m++) {
        mm(t, sv->d[2 * m], 0, sv->d[2 * m + 1], 0, 4.0, 0.0, k);
        accum(g, e->in[m], t, s);
    }
}
const OpDesc OP_FMAP_LOSS_ORTHOGONALITY = {"fmap_loss_orthogonality", orth_backward};

Tensor *fmap_loss_orthogonality(Graph *g, Tensor *cxy, Tensor *cyx) {
    const char *name = OP_FMAP_LOSS_ORTHOGONALITY.name;
    if (!graph_inputs_ok(g, name, &cxy, 1)) return NULL;  // cyx is optional
    if (!is_square(cxy) || (cyx && (!is_square(cyx) || cyx->rows != cxy->rows)))
        return graph_fail(g, name, cxy, cyx, "C_xy and C_yx must be square with the same k");
    int k = cxy->rows, n_in = cyx ? 2 : 1;
    size_t kk = (size_t)k * k;
    LossSaved *sv = new_saved(g, k, 0);
    if (!sv) return graph_fail(g, name, cxy, cyx, "out of memory");
    Tensor *ins[2] = {cxy, cyx};
    double v = 0.0;
    for (int m = 0; m < n_in; m++) {
        double *c = sv->d[2 * m] = dup_double(g, ins[m]);
        double *er = sv->d[2 * m + 1] = alloc_double(g, kk);
        if (!c || !er) return graph_fail(g, name, cxy, cyx, "out of memory");
        mm(er, c, 1, c, 0, 1.0, 0.0, k);
        sub_identity(er, k);
        v += sqsum(er, kk);
    }
    return finish_scalar(g, &OP_FMAP_LOSS_ORTHOGONALITY, v, ins, n_in, sv);
}

// ---- Laplacian commutativity -----------------------------------------------------------
// (C Λ_x − Λ_y C)_ij = C_ij (λ^x_j − λ^y_i), so L = Σ_ij W_ij C_ij², W_ij = (λ^x_j − λ^y_i)²/s²,
// and ∂L/∂C = 2 W ⊙ C. For C_yx the roles of λ^x and λ^y swap: W_yx = W_xyᵀ.

static void lap_backward(Graph *g, TapeEntry *e) {
    const LossSaved *sv = e->aux;
    int k = sv->k;
    double s = (double)e->out->grad[0];
    double *t = alloc_double(g, (size_t)k * k);
    if (!t) {
        graph_fail(g, "fmap_loss_laplacian_commutativity backward", e->in[0], NULL, "out of memory");
        return;
    }
    const double *w = sv->d[0];  // (k, k) W_xy
    for (int m = 0; m < e->n_in; m++) {
        const double *c = sv->d[1 + m];
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                double wij = m == 0 ? w[(size_t)i * k + j] : w[(size_t)j * k + i];
                t[(size_t)i * k + j] = 2.0 * wij * c[(size_t)i * k + j];
            }
        accum(g, e->in[m], t, s);
    }
}
const OpDesc OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY = {"fmap_loss_laplacian_commutativity", lap_backward};

Tensor *fmap_loss_laplacian_commutativity(Graph *g, Tensor *cxy, Tensor *cyx, const double *evals_x,
                                          const double *evals_y, double scale) {
    const char *name = OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY.name;
    if (!graph_inputs_ok(g, name, &cxy, 1)) return NULL;  // cyx is optional
    if (!is_square(cxy) || (cyx && (!is_square(cyx) || cyx->rows != cxy->rows)))
        return graph_fail(g, name, cxy, cyx, "C_xy and C_yx must be square with the same k");
    if (!evals_x || !evals_y) return graph_fail(g, name, cxy, cyx, "eigenvalues are NULL");
    int k = cxy->rows, n_in = cyx ? 2 : 1;
    double s = scale > 0.0 ? scale : fmax(evals_x[k - 1], evals_y[k - 1]);
    if (!(s > 0.0) || !isfinite(s)) {
        char msg[160];
        snprintf(msg, sizeof msg, "eigenvalue scale %g must be finite and > 0", s);
        return graph_fail(g, name, cxy, cyx, msg);
    }
    LossSaved *sv = new_saved(g, k, 0);
    if (!sv) return graph_fail(g, name, cxy, cyx, "out of memory");
    double *w = sv->d[0] = alloc_double(g, (size_t)k * k);
    if (!w) return graph_fail(g, name, cxy, cyx, "out of memory");
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            double d = (evals_x[j] - evals_y[i]) / s;
            w[(size_t)i * k + j] = d * d;
        }
    Tensor *ins[2] = {cxy, cyx};
    double v = 0.0;
    for (int m = 0; m < n_in; m++) {
        double *c = sv->d[1 + m] = dup_double(g, ins[m]);
        if (!c) return graph_fail(g, name, cxy, cyx, "out of memory");
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                double wij = m == 0 ? w[(size_t)i * k + j] : w[(size_t)j * k + i];
                v += wij * c[(size_t)i * k + j] * c[(size_t)i * k + j];
            }
    }
    return finish_scalar(g, &OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY, v, ins, n_in, sv);
}

// ---- descriptor commutativity ----------------------------------------------------------
// For each n: E_n = C_xy X_n − Y_n C_xy and F_n = C_yx Y_n − X_n C_yx; L = Σ ‖E_n‖² + ‖F_n‖².
// dL = 2⟨E_n, dC_xy X_n + C_xy dX_n − dY_n C_xy − Y_n dC_xy⟩ + (same for F_n), so
// ∂C_xy = 2 Σ (E_n X_nᵀ − Y_nᵀ E_n),  ∂X_n = 2 C_xyᵀ E_n − 2 F_n C_yxᵀ,
// ∂C_yx = 2 Σ (F_n Y_nᵀ − X_nᵀ F_n),  ∂Y_n = 2 C_yxᵀ F_n − 2 E_n C_xyᵀ.
// Inputs on the tape: [C_xy, ops_x, ops_y, C_yx?]; saved d: cxy, cyx, X, Y, E, F.

static void desc_backward(Graph *g, TapeEntry *e) {
    const LossSaved *sv = e->aux;
    int k = sv->k, n = sv->n;
    size_t kk = (size_t)k * k;
    double s = (double)e->out->grad[0];
    int two = e->n_in == 4;
    const double *cxy = sv->d[0], *cyx = sv->d[1], *x = sv->d[2], *y = sv->d[3], *E = sv->d[4],
                 *F = sv->d[5];
    double *gcxy = arena_calloc(&g->arena, sizeof(double) * kk);
    double *gcyx = arena_calloc(&g->arena, sizeof(double) * kk);
    double *gx = alloc_double(g, (size_t)n * kk);
    double *gy = alloc_double(g, (size_t)n * kk);
    if (!gcxy || !gcyx || !gx || !gy) {
        graph_fail(g, "fmap_loss_descriptor_commutativity backward", e->in[0], NULL, "out of memory");
        return;
    }
    for (int m = 0; m < n; m++) {
        const double *xm = x + m * kk, *ym = y + m * kk, *em = E + m * kk, *fm = F + m * kk;
        double *gxm = gx + m * kk, *gym = gy + m * kk;
        mm(gcxy, em, 0, xm, 1, 2.0, 1.0, k);
        mm(gcxy, ym, 1, em, 0, -2.0, 1.0, k);
        mm(gxm, cxy, 1, em, 0, 2.0, 0.0, k);
        mm(gym, em, 0, cxy, 1, -2.0, 0.0, k);
        if (two) {
            mm(gcyx, fm, 0, ym, 1, 2.0, 1.0, k);
            mm(gcyx, xm, 1, fm, 0, -2.0, 1.0, k);
            mm(gym, cyx, 1, fm, 0, 2.0, 1.0, k);
            mm(gxm, fm, 0, cyx, 1, -2.0, 1.0, k);
        }
    }
    accum(g, e->in[0], gcxy, s);
    accum(g, e->in[1], gx, s);
    accum(g, e->in[2], gy, s);
    if (two) accum(g, e->in[3], gcyx, s);
}
const OpDesc OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY = {"fmap_loss_descriptor_commutativity", desc_backward};

Tensor *fmap_loss_descriptor_commutativity(Graph *g, Tensor *cxy, Tensor *cyx, Tensor *ops_x,
                                           Tensor *ops_y) {
    const char *name = OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY.name;
    Tensor *req[3] = {cxy, ops_x, ops_y};  // cyx is optional
    if (!graph_inputs_ok(g, name, req, 3)) return NULL;
    if (!is_square(cxy) || (cyx && (!is_square(cyx) || cyx->rows != cxy->rows)))
        return graph_fail(g, name, cxy, cyx, "C_xy and C_yx must be square with the same k");
    int k = cxy->rows;
    if (ops_x->cols != k || ops_x->rows % k != 0 || ops_y->rows != ops_x->rows || ops_y->cols != k)
        return graph_fail(g, name, ops_x, ops_y,
                          "ops_x and ops_y must both be (n*k, k) with the k of C");
    int n = ops_x->rows / k;
    size_t kk = (size_t)k * k;
    LossSaved *sv = new_saved(g, k, n);
    if (!sv) return graph_fail(g, name, cxy, cyx, "out of memory");
    sv->d[0] = dup_double(g, cxy);
    sv->d[1] = cyx ? dup_double(g, cyx) : sv->d[0];
    sv->d[2] = dup_double(g, ops_x);
    sv->d[3] = dup_double(g, ops_y);
    sv->d[4] = alloc_double(g, (size_t)n * kk);
    sv->d[5] = alloc_double(g, (size_t)n * kk);
    for (int i = 0; i < 6; i++)
        if (!sv->d[i]) return graph_fail(g, name, cxy, cyx, "out of memory");
    double v = 0.0;
    for (int m = 0; m < n; m++) {
        const double *xm = sv->d[2] + m * kk, *ym = sv->d[3] + m * kk;
        double *em = sv->d[4] + m * kk, *fm = sv->d[5] + m * kk;
        mm(em, sv->d[0], 0, xm, 0, 1.0, 0.0, k);
        mm(em, ym, 0, sv->d[0], 0, -1.0, 1.0, k);
        v += sqsum(em, kk);
        if (cyx) {
            mm(fm, sv->d[1], 0, ym, 0, 1.0, 0.0, k);
            mm(fm, xm, 0, sv->d[1], 0, -1.0, 1.0, k);
            v += sqsum(fm, kk);
        }
    }
    Tensor *ins[4] = {cxy, ops_x, ops_y, cyx};
    return finish_scalar(g, &OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY, v, ins, cyx ? 4 : 3, sv);
}

// ---- supervised ------------------------------------------------------------------------
// L = ‖C − C_gt‖², ∂L/∂C = 2 (C − C_gt).

static void sup_backward(Graph *g, TapeEntry *e) {
    const LossSaved *sv = e->aux;
    accum(g, e->in[0], sv->d[0], 2.0 * (double)e->out->grad[0]);
}
const OpDesc OP_FMAP_LOSS_SUPERVISED = {"fmap_loss_supervised", sup_backward};

Tensor *fmap_loss_supervised(Graph *g, Tensor *c, const double *c_gt) {
    const char *name = OP_FMAP_LOSS_SUPERVISED.name;
    if (!graph_inputs_ok(g, name, &c, 1)) return NULL;
    if (!c_gt) return graph_fail(g, name, c, NULL, "C_gt is NULL");
    size_t n = tensor_numel(c);
    LossSaved *sv = new_saved(g, c->rows, 0);
    double *d = sv ? (sv->d[0] = alloc_double(g, n)) : NULL;
    if (!d) return graph_fail(g, name, c, NULL, "out of memory");
    for (size_t i = 0; i < n; i++) d[i] = (double)c->data[i] - c_gt[i];
    Tensor *ins[1] = {c};
    return finish_scalar(g, &OP_FMAP_LOSS_SUPERVISED, sqsum(d, n), ins, 1, sv);
}

// ---- SURFMNet total --------------------------------------------------------------------

int fmap_sample_descriptors(int *cols, int n_total, double frac, Rng *rng) {
    int n = (int)floor(frac * n_total);
    if (n < 1) n = 1;
    if (n > n_total) n = n_total;
    for (int i = 0; i < n_total; i++) cols[i] = i;
    // Partial Fisher-Yates: the first n slots are a uniform sample without replacement.
    for (int i = 0; i < n; i++) {
        int j = i + (int)rng_below(rng, (uint64_t)(n_total - i));
        int t = cols[i];
        cols[i] = cols[j];
        cols[j] = t;
    }
    return n;
}

SurfmnetWeights fmap_surfmnet_default_weights(void) {
    SurfmnetWeights w = {.bij = 1e3, .orth = 1e3, .lap = 1.0, .desc = 1e5, .lap_scale = 1.0,
                         .sub_pre = 0.2, .desc_mean_entries = 1};
    return w;
}

static Tensor *add_weighted(Graph *g, Tensor *total, Tensor *term, double w) {
    if (!term) return NULL;
    Tensor *t = w == 1.0 ? term : ag_scale(g, term, w);
    return total ? ag_add(g, total, t) : t;
}

Tensor *fmap_loss_surfmnet(Graph *g, Tensor *cxy, Tensor *cyx, const SurfmnetShape *x,
                           const SurfmnetShape *y, const SurfmnetWeights *w, Rng *rng,
                           SurfmnetTerms *terms) {
    if (g->err.failed) return NULL;
    const char *name = "fmap_loss_surfmnet";
    if (!cxy || !cyx || !w) return graph_fail(g, name, cxy, cyx, "C_xy, C_yx and weights are required");
    SurfmnetTerms tm = {0};
    Tensor *total = NULL;
    if (w->bij != 0.0) {
        Tensor *t = fmap_loss_bijectivity(g, cxy, cyx);
        if (!t) return NULL;
        tm.bij = (double)t->data[0];
        if (!(total = add_weighted(g, total, t, w->bij))) return NULL;
    }
    if (w->orth != 0.0) {
        Tensor *t = fmap_loss_orthogonality(g, cxy, cyx);
        if (!t) return NULL;
        tm.orth = (double)t->data[0];
        if (!(total = add_weighted(g, total, t, w->orth))) return NULL;
    }
    if (w->lap != 0.0) {
        if (!x || !y) return graph_fail(g, name, cxy, cyx, "the Laplacian term needs both shapes");
        Tensor *t = fmap_loss_laplacian_commutativity(g, cxy, cyx, x->basis.evals, y->basis.evals, w->lap_scale);
        if (!t) return NULL;
        tm.lap = (double)t->data[0];
        if (!(total = add_weighted(g, total, t, w->lap))) return NULL;
    }
    if (w->desc != 0.0) {
        if (!x || !y || !x->feat || !y->feat)
            return graph_fail(g, name, cxy, cyx, "the descriptor term needs both shapes' features");
        if (x->feat->cols != y->feat->cols)
            return graph_fail(g, name, x->feat, y->feat, "both shapes need the same descriptor count");
        if (!(w->sub_pre > 0.0 && w->sub_pre <= 1.0))
            return graph_fail(g, name, x->feat, y->feat, "sub_pre must be in (0, 1]");
        int p = x->feat->cols, k = cxy->rows;
        int *cols = arena_alloc(&g->arena, sizeof(int) * (size_t)p);
        if (!cols) return graph_fail(g, name, cxy, cyx, "out of memory");
        int n;
        if (w->sub_pre < 1.0) {
            if (!rng) return graph_fail(g, name, cxy, cyx, "sub_pre < 1 needs an Rng");
            n = fmap_sample_descriptors(cols, p, w->sub_pre, rng);
        } else {
            n = p;
            for (int i = 0; i < p; i++) cols[i] = i;
        }
        const FmapBasis *bx = &x->basis, *by = &y->basis;
        Tensor *ox = fmap_multiplication_operators(g, x->feat, bx->evecs, bx->ld, bx->mass, k, cols, n);
        Tensor *oy = fmap_multiplication_operators(g, y->feat, by->evecs, by->ld, by->mass, k, cols, n);
        Tensor *t = fmap_loss_descriptor_commutativity(g, cxy, cyx, ox, oy);
        if (!t) return NULL;
        double per = w->desc_mean_entries ? 1.0 / ((double)k * k) : 1.0;
        tm.desc = per * (double)t->data[0];
        tm.n_desc = n;
        if (!(total = add_weighted(g, total, t, w->desc * per))) return NULL;
    }
    if (!total) return graph_fail(g, name, cxy, cyx, "every weight is 0: nothing to optimise");
    tm.total = (double)total->data[0];
    if (terms) *terms = tm;
    return total;
}
