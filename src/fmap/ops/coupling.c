// The functional-map / soft-point-map coupling loss (see coupling.h) as one fused autograd op.
//
// Forward, with n = n_tgt, s = n_src samples:
//   Û = rows of f_src at S_src, normalised          (s, P);  norms ν_src (s)
//   V̂ = rows of f_tgt at S_tgt, normalised          (n, P);  norms ν_tgt (n)
//   Π = softmax_rows(V̂ Ûᵀ / τ)                       (n, s)
//   R = Φ_tgt[S_tgt] C − Π Φ_src[S_src]              (n, k)
//   L = w Σ_i m_i ‖R_i‖²,  w = V_tgt / n.
// Backward (upstream scalar γ): dR_i = 2γ w m_i R_i; dC = Φ_tgt[S]ᵀ dR; dΠ = −dR Φ_src[S]ᵀ;
//   dZ = Π ⊙ (dΠ − rowsum(dΠ ⊙ Π)) / τ (softmax); dV̂ = dZ Û, dÛ = dZᵀ V̂;
//   d f_i = (d f̂_i − f̂_i ⟨f̂_i, d f̂_i⟩) / ν_i at each sampled row (normalisation).
#include "fmap/ops/coupling.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "autograd/ops.h"
#include "core/arena.h"

typedef struct CouplingSaved {
    int n, s, k, P;
    double tau, w;
    const int *samp_src, *samp_tgt;  // (s), (n): caller-owned
    real *u, *v;                     // (s, P), (n, P) normalised sampled features
    real *nu_src, *nu_tgt;           // (s), (n) norms before normalisation
    real *pi;                        // (n, s) soft map
    real *phi_src, *phi_tgt;         // (s, k), (n, k) sampled basis
    real *res;                       // (n, k) R
    real *m;                         // (n) tgt mass at the samples
} CouplingSaved;

static void coupling_backward(Graph *g, TapeEntry *e);
const OpDesc OP_FMAP_LOSS_COUPLING = {"fmap_loss_coupling", coupling_backward};

// Gathers rows idx of x (rows, P) into out (n, P), normalised; norms into nu. Returns the
// position of a zero row, or −1.
static int gather_normalised(real *out, real *nu, const Tensor *x, const int *idx, int n) {
    int P = x->cols, bad = -1;
    for (int i = 0; i < n; i++) {
        const real *row = x->data + (size_t)idx[i] * P;
        double ss = 0.0;
        for (int c = 0; c < P; c++) ss += (double)row[c] * row[c];
        double len = sqrt(ss);
        if (!(len > 0.0) && bad < 0) bad = i;
        nu[i] = (real)len;
        real inv = (real)(len > 0.0 ? 1.0 / len : 0.0);
        for (int c = 0; c < P; c++) out[(size_t)i * P + c] = row[c] * inv;
    }
    return bad;
}

static void gather_basis(real *out, const CouplingShape *sh, int k) {
    for (int i = 0; i < sh->n; i++)
        for (int c = 0; c < k; c++) out[(size_t)i * k + c] = (real)sh->basis.evecs[(size_t)sh->samples[i] * sh->basis.ld + c];
}

static int samples_ok(const CouplingShape *sh) {
    if (!sh->samples || sh->n < 1 || sh->n > sh->basis.nv) return 0;
    for (int i = 0; i < sh->n; i++)
        if (sh->samples[i] < 0 || sh->samples[i] >= sh->basis.nv) return 0;
    return 1;
}

Tensor *fmap_loss_coupling(Graph *g, Tensor *c, Tensor *f_src, Tensor *f_tgt, const CouplingShape *src,
                           const CouplingShape *tgt, double tau) {
    const char *name = OP_FMAP_LOSS_COUPLING.name;
    Tensor *req[3] = {c, f_src, f_tgt};
    if (!graph_inputs_ok(g, name, req, 3)) return NULL;
    if (!src || !tgt || !src->basis.evecs || !tgt->basis.evecs || !tgt->basis.mass)
        return graph_fail(g, name, c, f_src, "NULL input: src and tgt need evecs, tgt its mass");
    int k = c->rows, P = f_src->cols;
    if (c->cols != k || k > src->basis.ld || k > tgt->basis.ld)
        return graph_fail(g, name, c, NULL, "C must be square (k, k) with k <= the number of eigenvectors");
    if (f_tgt->cols != P) return graph_fail(g, name, f_src, f_tgt, "the two feature tensors must have the same width");
    if (f_src->rows != src->basis.nv || f_tgt->rows != tgt->basis.nv)
        return graph_fail(g, name, f_src, f_tgt, "feature rows must equal each shape's vertex count");
    if (!samples_ok(src) || !samples_ok(tgt))
        return graph_fail(g, name, f_src, f_tgt, "vertex samples must be 1..nv ids in [0, nv)");
    if (!(tau > 0.0) || !isfinite(tau)) return graph_fail(g, name, c, NULL, "the softmax temperature tau must be > 0");

    int n = tgt->n, s = src->n;
    CouplingSaved *sv = arena_calloc(&g->arena, sizeof *sv);
    if (!sv) return graph_fail(g, name, c, NULL, "out of memory");
    sv->n = n, sv->s = s, sv->k = k, sv->P = P, sv->tau = tau, sv->w = (double)tgt->basis.nv / n;
    sv->samp_src = src->samples, sv->samp_tgt = tgt->samples;
    Arena *a = &g->arena;
    sv->u = arena_alloc(a, sizeof(real) * (size_t)s * P);
    sv->v = arena_alloc(a, sizeof(real) * (size_t)n * P);
    sv->nu_src = arena_alloc(a, sizeof(real) * (size_t)s);
    sv->nu_tgt = arena_alloc(a, sizeof(real) * (size_t)n);
    sv->pi = arena_alloc(a, sizeof(real) * (size_t)n * s);
    sv->phi_src = arena_alloc(a, sizeof(real) * (size_t)s * k);
    sv->phi_tgt = arena_alloc(a, sizeof(real) * (size_t)n * k);
    sv->res = arena_alloc(a, sizeof(real) * (size_t)n * k);
    sv->m = arena_alloc(a, sizeof(real) * (size_t)n);
    if (!sv->u || !sv->v || !sv->nu_src || !sv->nu_tgt || !sv->pi || !sv->phi_src || !sv->phi_tgt || !sv->res || !sv->m)
        return graph_fail(g, name, c, NULL, "out of memory");

    int bad_src = gather_normalised(sv->u, sv->nu_src, f_src, src->samples, s);
    int bad_tgt = gather_normalised(sv->v, sv->nu_tgt, f_tgt, tgt->samples, n);
    if (bad_src >= 0 || bad_tgt >= 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "the feature row of %s vertex %d is zero: it cannot be normalised",
                 bad_src >= 0 ? "src" : "tgt", bad_src >= 0 ? src->samples[bad_src] : tgt->samples[bad_tgt]);
        return graph_fail(g, name, f_src, f_tgt, msg);
    }
    gather_basis(sv->phi_src, src, k);
    gather_basis(sv->phi_tgt, tgt, k);
    for (int i = 0; i < n; i++) sv->m[i] = (real)tgt->basis.mass[tgt->samples[i]];

    // Π = softmax_rows(V̂ Ûᵀ / τ): the logits lie in [−1/τ, 1/τ], the row max is subtracted.
    real_gemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, s, P, (real)(1.0 / tau), sv->v, P, sv->u, P, 0, sv->pi, s);
#pragma omp parallel for schedule(static) if ((size_t)n * s > 100000)
    for (int i = 0; i < n; i++) {
        real *row = sv->pi + (size_t)i * s;
        real mx = row[0];
        for (int j = 1; j < s; j++) mx = row[j] > mx ? row[j] : mx;
        double z = 0.0;
        for (int j = 0; j < s; j++) {
            row[j] = (real)exp((double)(row[j] - mx));
            z += row[j];
        }
        real inv = (real)(1.0 / z);
        for (int j = 0; j < s; j++) row[j] *= inv;
    }
    // R = Φ_tgt[S] C − Π Φ_src[S].
    real_gemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, k, k, 1, sv->phi_tgt, k, c->data, k, 0, sv->res, k);
    real_gemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, k, s, -1, sv->pi, s, sv->phi_src, k, 1, sv->res, k);
    double loss = 0.0;
    for (int i = 0; i < n; i++) {
        double ss = 0.0;
        for (int q = 0; q < k; q++) ss += (double)sv->res[(size_t)i * k + q] * sv->res[(size_t)i * k + q];
        loss += sv->m[i] * ss;
    }
    loss *= sv->w;
    if (!isfinite(loss)) return graph_fail(g, name, f_src, f_tgt, "the loss is not finite: the features contain NaN/Inf");

    Tensor *out = graph_tensor(g, 1, 1, name);
    if (!out) return NULL;
    out->data[0] = (real)loss;
    Tensor *ins[3] = {c, f_src, f_tgt};
    TapeEntry *e = graph_record(g, &OP_FMAP_LOSS_COUPLING, out, ins, 3);
    if (e) e->aux = sv;
    return out;
}

// d f_rows(idx) += (d f̂ − f̂ ⟨f̂, d f̂⟩) / ν for the sampled rows.
static void scatter_normalised_grad(real *grad, const real *fhat, const real *dfhat, const real *nu, const int *idx,
                                    int n, int P) {
    for (int i = 0; i < n; i++) {
        const real *fh = fhat + (size_t)i * P, *dh = dfhat + (size_t)i * P;
        double dot = 0.0;
        for (int c = 0; c < P; c++) dot += (double)fh[c] * dh[c];
        double inv = 1.0 / nu[i];
        real *gr = grad + (size_t)idx[i] * P;
        for (int c = 0; c < P; c++) gr[c] += (real)((dh[c] - fh[c] * dot) * inv);
    }
}

static void coupling_backward(Graph *g, TapeEntry *e) {
    CouplingSaved *sv = e->aux;
    Tensor *c = e->in[0], *f_src = e->in[1], *f_tgt = e->in[2];
    int n = sv->n, s = sv->s, k = sv->k, P = sv->P;
    double gam = (double)e->out->grad[0];
    Arena *a = &g->arena;
    real *dr = arena_alloc(a, sizeof(real) * (size_t)n * k);  // (n, k)
    if (!dr) {
        graph_fail(g, OP_FMAP_LOSS_COUPLING.name, c, NULL, "backward: out of memory");
        return;
    }
    for (int i = 0; i < n; i++) {
        real f = (real)(2.0 * gam * sv->w * sv->m[i]);
        for (int q = 0; q < k; q++) dr[(size_t)i * k + q] = f * sv->res[(size_t)i * k + q];
    }
    if (c->requires_grad)
        real_gemm(CblasRowMajor, CblasTrans, CblasNoTrans, k, k, n, 1, sv->phi_tgt, k, dr, k, 1, graph_grad(g, c), k);
    if (!f_src->requires_grad && !f_tgt->requires_grad) return;

    real *dz = arena_alloc(a, sizeof(real) * (size_t)n * s);  // (n, s): dΠ, then dZ in place
    real *du = arena_alloc(a, sizeof(real) * (size_t)s * P);  // (s, P)
    real *dv = arena_alloc(a, sizeof(real) * (size_t)n * P);  // (n, P)
    if (!dz || !du || !dv) {
        graph_fail(g, OP_FMAP_LOSS_COUPLING.name, f_src, f_tgt, "backward: out of memory");
        return;
    }
    real_gemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, s, k, -1, dr, k, sv->phi_src, k, 0, dz, s);
    real inv_tau = (real)(1.0 / sv->tau);
#pragma omp parallel for schedule(static) if ((size_t)n * s > 100000)
    for (int i = 0; i < n; i++) {
        real *d = dz + (size_t)i * s;
        const real *p = sv->pi + (size_t)i * s;
        double dot = 0.0;
        for (int j = 0; j < s; j++) dot += (double)d[j] * p[j];
        for (int j = 0; j < s; j++) d[j] = p[j] * (d[j] - (real)dot) * inv_tau;
    }
    if (f_tgt->requires_grad) {
        real_gemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, P, s, 1, dz, s, sv->u, P, 0, dv, P);
        scatter_normalised_grad(graph_grad(g, f_tgt), sv->v, dv, sv->nu_tgt, sv->samp_tgt, n, P);
    }
    if (f_src->requires_grad) {
        real_gemm(CblasRowMajor, CblasTrans, CblasNoTrans, s, P, n, 1, dz, s, sv->v, P, 0, du, P);
        scatter_normalised_grad(graph_grad(g, f_src), sv->u, du, sv->nu_src, sv->samp_src, s, P);
    }
}

int fmap_coupling_sample(int *idx, int nv, int n, Rng *rng) {
    for (int i = 0; i < nv; i++) idx[i] = i;
    if (n >= nv) return nv;
    for (int i = 0; i < n; i++) {
        int j = i + (int)rng_below(rng, (uint64_t)(nv - i));
        int t = idx[i];
        idx[i] = idx[j];
        idx[j] = t;
    }
    return n;
}
