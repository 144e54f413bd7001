// The Sinkhorn alignment loss (sinkhorn_loss.h) as one fused autograd op on the double
// kernels of sinkhorn.h.
#include "fmap/ops/sinkhorn_loss.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/arena.h"
#include "fmap/sinkhorn.h"

// n1 = n_y rows of P (the fixed side V), n2 = n_x columns (the transformed side U).
typedef struct SinkhornSaved {
    int n1, n2, kx, ky, iters;
    double eps_d;     // ε · mean(D)
    double sum_d;     // Σ D
    double *phi_x;    // (n2, kx) sampled rows of Φ_x
    double *u, *v;    // (n2, ky) U = Φ_x[S_x] Cᵀ, (n1, ky) V = Φ_y[S_y]
    double *z, *p;    // (n1, n2) log-kernel and soft map y → x
    double *f, *gpot; // (iters + 1, n1), (iters + 1, n2) Sinkhorn potentials
    double *res;      // (n1, ky) R = V − P U
} SinkhornSaved;

static void sinkhorn_loss_backward(Graph *g, TapeEntry *e);
const OpDesc OP_FMAP_LOSS_SINKHORN = {"fmap_loss_sinkhorn", sinkhorn_loss_backward};

static int samples_ok(const SinkhornShape *s) {
    if (!s->samples || s->n < 1) return 0;
    for (int i = 0; i < s->n; i++)
        if (s->samples[i] < 0 || s->samples[i] >= s->basis.nv) return 0;
    return 1;
}

static void gather_rows(double *out, const SinkhornShape *s, int k) {
    for (int i = 0; i < s->n; i++) memcpy(out + (size_t)i * k, s->basis.evecs + (size_t)s->samples[i] * s->basis.ld, sizeof(double) * k);
}

Tensor *fmap_loss_sinkhorn(Graph *g, Tensor *c, const SinkhornShape *x, const SinkhornShape *y, double eps, int iters) {
    const char *name = OP_FMAP_LOSS_SINKHORN.name;
    Tensor *req[1] = {c};
    if (!graph_inputs_ok(g, name, req, 1)) return NULL;
    if (!x || !y || !x->basis.evecs || !y->basis.evecs) return graph_fail(g, name, c, NULL, "NULL shape or basis");
    int ky = c->rows, kx = c->cols;
    char msg[300];
    if (kx > x->basis.ld || ky > y->basis.ld) {
        snprintf(msg, sizeof msg, "C is (%d, %d) but the bases have %d (x) and %d (y) eigenvectors", ky, kx, x->basis.ld, y->basis.ld);
        return graph_fail(g, name, c, NULL, msg);
    }
    if (!samples_ok(x) || !samples_ok(y))
        return graph_fail(g, name, c, NULL, "vertex samples must be 1..n ids in [0, nv) on both shapes");
    if (!(eps > 0.0) || !isfinite(eps)) {
        snprintf(msg, sizeof msg, "eps=%g must be > 0 (relative to the mean squared distance; the paper: 0.02)", eps);
        return graph_fail(g, name, c, NULL, msg);
    }
    if (iters < 0) return graph_fail(g, name, c, NULL, "the number of Sinkhorn iterations must be >= 0");
    for (size_t q = 0; q < (size_t)kx * ky; q++)
        if (!isfinite((double)c->data[q])) return graph_fail(g, name, c, NULL, "C contains NaN or Inf");

    int n1 = y->n, n2 = x->n;
    size_t nn = (size_t)n1 * n2;
    Arena *a = &g->arena;
    SinkhornSaved *sv = arena_calloc(a, sizeof *sv);
    if (!sv) return graph_fail(g, name, c, NULL, "out of memory");
    sv->n1 = n1, sv->n2 = n2, sv->kx = kx, sv->ky = ky, sv->iters = iters;
    sv->phi_x = arena_alloc(a, sizeof(double) * (size_t)n2 * kx);
    sv->u = arena_alloc(a, sizeof(double) * (size_t)n2 * ky);
    sv->v = arena_alloc(a, sizeof(double) * (size_t)n1 * ky);
    sv->z = arena_alloc(a, sizeof(double) * nn);
    sv->p = arena_alloc(a, sizeof(double) * nn);
    sv->f = arena_alloc(a, sizeof(double) * (size_t)(iters + 1) * n1);
    sv->gpot = arena_alloc(a, sizeof(double) * (size_t)(iters + 1) * n2);
    sv->res = arena_alloc(a, sizeof(double) * (size_t)n1 * ky);
    double *cd = arena_alloc(a, sizeof(double) * (size_t)ky * kx);
    double *un = arena_alloc(a, sizeof(double) * (size_t)n2);
    double *vn = arena_alloc(a, sizeof(double) * (size_t)n1);
    double *scratch = arena_alloc(a, sizeof(double) * 2 * (size_t)n2);
    if (!sv->phi_x || !sv->u || !sv->v || !sv->z || !sv->p || !sv->f || !sv->gpot || !sv->res || !cd || !un || !vn ||
        !scratch) {
        snprintf(msg, sizeof msg, "out of memory for the %d x %d soft map (fewer vertex samples?)", n1, n2);
        return graph_fail(g, name, c, NULL, msg);
    }
    for (size_t q = 0; q < (size_t)ky * kx; q++) cd[q] = (double)c->data[q];
    gather_rows(sv->phi_x, x, kx);
    gather_rows(sv->v, y, ky);
    // U = Φ_x[S_x] Cᵀ; D_ij = ‖V_i‖² + ‖U_j‖² − 2 V_i·U_j (into z, then Z = −D/ε_D).
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n2, ky, kx, 1.0, sv->phi_x, kx, cd, kx, 0.0, sv->u, ky);
    for (int j = 0; j < n2; j++) {
        double s = 0;
        for (int q = 0; q < ky; q++) s += sv->u[(size_t)j * ky + q] * sv->u[(size_t)j * ky + q];
        un[j] = s;
    }
    for (int i = 0; i < n1; i++) {
        double s = 0;
        for (int q = 0; q < ky; q++) s += sv->v[(size_t)i * ky + q] * sv->v[(size_t)i * ky + q];
        vn[i] = s;
    }
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n1, n2, ky, -2.0, sv->v, ky, sv->u, ky, 0.0, sv->z, n2);
    double sum_d = 0.0;
    for (int i = 0; i < n1; i++) {
        double *zr = sv->z + (size_t)i * n2, rs = 0.0;
        for (int j = 0; j < n2; j++) {
            zr[j] += vn[i] + un[j];
            rs += zr[j];
        }
        sum_d += rs;
    }
    if (!(sum_d > 0.0) || !isfinite(sum_d))
        return graph_fail(g, name, c, NULL,
                          "all spectral embeddings coincide (mean squared distance 0): the samples are one point "
                          "mapped onto itself");
    sv->sum_d = sum_d;
    sv->eps_d = eps * sum_d / (double)nn;
    double inv = -1.0 / sv->eps_d;
    for (size_t q = 0; q < nn; q++) sv->z[q] *= inv;
    fmap_sinkhorn_log(sv->p, sv->f, sv->gpot, sv->z, n1, n2, iters, scratch);
    // R = V − P U, L = (1/n1) Σ ‖R_i‖².
    memcpy(sv->res, sv->v, sizeof(double) * (size_t)n1 * ky);
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n1, ky, n2, -1.0, sv->p, n2, sv->u, ky, 1.0, sv->res, ky);
    double loss = 0.0;
    for (size_t q = 0; q < (size_t)n1 * ky; q++) loss += sv->res[q] * sv->res[q];
    loss /= n1;
    if (!isfinite(loss)) return graph_fail(g, name, c, NULL, "the loss is not finite");
    Tensor *out = graph_tensor(g, 1, 1, name);
    if (!out) return NULL;
    out->data[0] = (real)loss;
    Tensor *ins[1] = {c};
    TapeEntry *te = graph_record(g, &OP_FMAP_LOSS_SINKHORN, out, ins, 1);
    if (te) te->aux = sv;
    return out;
}

static void sinkhorn_loss_backward(Graph *g, TapeEntry *e) {
    SinkhornSaved *sv = e->aux;
    Tensor *c = e->in[0];
    if (!c->requires_grad) return;
    int n1 = sv->n1, n2 = sv->n2, kx = sv->kx, ky = sv->ky;
    size_t nn = (size_t)n1 * n2;
    double gam = (double)e->out->grad[0];
    Arena *a = &g->arena;
    double *gr = arena_alloc(a, sizeof(double) * (size_t)n1 * ky);  // R̄ (n1, ky)
    double *gu = arena_alloc(a, sizeof(double) * (size_t)n2 * ky);  // Ū (n2, ky)
    double *colsum = arena_calloc(a, sizeof(double) * (size_t)n2);
    double *gp = arena_alloc(a, sizeof(double) * nn);               // P̄
    double *gz = arena_calloc(a, sizeof(double) * nn);              // Z̄, then D̄
    double *scratch = arena_alloc(a, sizeof(double) * 3 * (size_t)n2);
    double *gc = arena_alloc(a, sizeof(double) * (size_t)ky * kx);
    if (!gr || !gu || !colsum || !gp || !gz || !scratch || !gc) {
        graph_fail(g, OP_FMAP_LOSS_SINKHORN.name, c, NULL, "backward: out of memory");
        return;
    }
    double s = 2.0 * gam / n1;
    for (size_t q = 0; q < (size_t)n1 * ky; q++) gr[q] = s * sv->res[q];
    // Through R = V − P U: Ū = −Pᵀ R̄, P̄ = −R̄ Uᵀ.
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, n2, ky, n1, -1.0, sv->p, n2, gr, ky, 0.0, gu, ky);
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n1, n2, ky, -1.0, gr, ky, sv->u, ky, 0.0, gp, n2);
    fmap_sinkhorn_log_backward(gz, gp, sv->p, sv->z, sv->f, sv->gpot, n1, n2, sv->iters, scratch);
    // D̄ = −Z̄/ε_D − (Σ Z̄ ∘ Z)/Σ D, and through D_ij = ‖V_i − U_j‖²: Ū += 2 (colsum(D̄) U − D̄ᵀ V).
    double zz = 0.0;
    for (size_t q = 0; q < nn; q++) zz += gz[q] * sv->z[q];
    double shift = -zz / sv->sum_d, inv = -1.0 / sv->eps_d;
    for (int i = 0; i < n1; i++) {
        double *dr = gz + (size_t)i * n2;
        for (int j = 0; j < n2; j++) {
            dr[j] = dr[j] * inv + shift;
            colsum[j] += dr[j];
        }
    }
    for (int j = 0; j < n2; j++)
        for (int q = 0; q < ky; q++) gu[(size_t)j * ky + q] += 2.0 * colsum[j] * sv->u[(size_t)j * ky + q];
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, n2, ky, n1, -2.0, gz, n2, sv->v, ky, 1.0, gu, ky);
    // C̄ = Ūᵀ Φ_x[S_x].
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, ky, kx, n2, 1.0, gu, ky, sv->phi_x, kx, 0.0, gc, kx);
    real *d = graph_grad(g, c);
    for (size_t q = 0; q < (size_t)ky * kx; q++) d[q] += (real)gc[q];
}

int fmap_sample_by_mass(int *idx, double *cdf, const double *mass, int nv, int n, Rng *rng) {
    if (!idx || !cdf || !mass || nv < 1 || n < 1) return -1;
    double sum = 0;
    for (int i = 0; i < nv; i++) {
        if (!(mass[i] >= 0) || !isfinite(mass[i])) return -1;
        sum += mass[i];
        cdf[i] = sum;
    }
    if (!(sum > 0) || !isfinite(sum)) return -1;
    for (int s = 0; s < n; s++) {
        // The first i with cdf[i] > u: a vertex of zero mass is never drawn.
        double u = rng_uniform(rng) * sum;
        int lo = 0, hi = nv - 1;
        while (lo < hi) {
            int mid = lo + (hi - lo) / 2;
            if (cdf[mid] > u) hi = mid;
            else lo = mid + 1;
        }
        idx[s] = lo;
    }
    return n;
}
