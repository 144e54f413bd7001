// Generalised eigenpairs of the cotan Laplacian: L φ = λ M φ, M diagonal.
//
// Reduction. ψ = M^{1/2} φ turns the problem into S ψ = λ ψ with S = M^{-1/2} L M^{-1/2}
// (symmetric PSD). ARPACK-NG's dsaupd/dseupd run in mode 3 (shift-invert, bmat = 'I') on
// OP = (S - σI)^{-1}, applied through a CHOLMOD factor of S - σI computed once per shift
// (cholmod_util.h). Eigenvectors come back Euclidean-orthonormal in ψ, so φ = M^{-1/2} ψ is
// M-orthonormal.
//
// Factorisation: simplicial LDLᵀ. Measured on a 5k-vertex FAUST_r mesh (1 core): numeric
// factorisation 1.8 ms and one solve 0.07 ms, against 8.0 ms and 0.18 ms for supernodal LLᵀ
// (the factor has only ~82k entries, too sparse for supernodal BLAS to pay). LDLᵀ also works
// for the indefinite S - σI of interior shifts, and its D gives the inertia (the number of
// eigenvalues below σ, Sylvester's law), used to prove that no eigenvalue was missed.
//
// Method (GEOM_EIGS_AUTO = bands, falling back to one run):
//  - one run (GEOM_EIGS_ARPACK): the k + 2 eigenvalues nearest σ_0 < 0, ncv = 2k + 1.
//    ARPACK's own work (reorthogonalising against ncv vectors, restarts, Ritz vectors) grows
//    like V·ncv² and dominates for k = 128.
//  - bands (GEOM_EIGS_BANDS; Vallet & Lévy, "Spectral geometry processing with manifold
//    harmonics", Eurographics 2008): band 0 at σ_0 takes the lowest band_nev eigenvalues; each
//    next shift is placed from the eigenvalue density of the previous band (Weyl's law makes
//    it nearly constant on surfaces) so that its band_nev nearest eigenvalues overlap the
//    previous band by a few. Each band is trusted within distance t = r(1 - 1e-6) of its shift
//    (r = distance of its farthest eigenvalue: everything nearer was found, unless ARPACK
//    missed an eigenvalue, see below). Consecutive bands are joined at the midpoint of the
//    widest gap between known eigenvalues inside their overlap, so every eigenvalue is taken
//    from exactly one band (no duplicates, no holes). The small Krylov bases (ncv ≈ 2·band_nev)
//    make the V·ncv² work several times smaller; factorisations are cheap (above).
//  - verification (both methods): the count of eigenvalues accepted in [σ_i, σ_{i+1}) must
//    equal inertia(σ_{i+1}) - inertia(σ_i), and in [σ_last, τ) for a τ in the gap after the
//    k-th eigenvalue (one more factorisation). A single-vector Lanczos method can miss copies
//    of (near-)multiple eigenvalues (symmetric shapes, several identical components); a deficit
//    is repaired by a deflated ARPACK run (projecting out every accepted eigenvector) at the
//    window's centre, then re-checked. If the count still disagrees, bands fall back to one
//    run, and one run fails with a message.
//  - merge: the accepted vectors of different bands are orthogonal only up to their residuals
//    (max|ΨᵀΨ - I| measured 4e-13 .. 4e-11 on FAUST_r at tol 1e-10). Above 1e-12, a Cholesky
//    orthonormalisation (ΨᵀΨ = RᵀR, Ψ ← ΨR⁻¹) restores orthonormality to rounding, moving each
//    vector by O(1e-11), well below its own error; above 1e-8 (something went wrong) a full
//    Rayleigh-Ritz step on span(Ψ) (ΨᵀSΨ y = μ ΨᵀΨ y, LAPACK dsygvd) is used instead.
//  - small problems (V ≤ 800, or k close to V) use dense LAPACK dsyevr on S instead.
//
// Measured (tr_reg_080, V = 5000, K = 128, tol 1e-10, 1 core, process CPU time, min of 7 on a
// loaded shared machine): one ARPACK run ~335 ms (ARPACK's own work ~75%); bands with
// band_nev = 16 / 20 / 24 / 32 / 40 (ncv = 2·band_nev + 1): ~128 / 129 / 112 / 126 / 150-200 ms,
// 24 kept (7 bands, 8 factorisations, ~480 solves, no repairs on any FAUST_r shape tried);
// smaller ncv per band (e.g. 40 at band_nev 24) or other overlaps were not faster. scipy's
// eigsh on the same matrices in the same runs: ~350 ms CPU (bench/run operators). perf showed
// page faults of freshly allocated buffers at ~15%, hence the reused ARPACK workspace and the
// zero-copy merge.
//
// Shift. σ_0 = -1e-6 · tr(L)/tr(M). tr(L)/tr(M) is the mass-weighted mean of L_ii/M_ii, a scale
// ~ λ_max/2 of the mesh that follows λ ∝ 1/s² under scaling, so the choice is scale
// invariant. |σ_0| ≪ λ_1 (for a unit-area FAUST shape λ_1 ≈ 5.75, |σ_0| ≈ 0.02): the wanted
// eigenvalues of OP, 1/(λ - σ), barely move; and cond(S - σ_0 I) ≈ λ_max/|σ_0| ≈ 1e6 is far
// from 1/ε, so the factorisation sees a positive definite matrix although S is singular
// (constants are in its kernel). On failure (a zero pivot, a negative pivot at σ_0, ARPACK
// info ≠ 0 or too few converged Ritz values) σ_0 is multiplied by 100, up to three times,
// then the call fails with a message.
//
// Determinism: ARPACK starts from a fixed vector (info = 1, resid from a xoshiro stream with a
// fixed seed), all arithmetic is sequential or in fixed-order BLAS calls, and each eigenvector
// gets a canonical sign: its entry of largest |φ_i| (the lowest index among exact ties) is
// made positive. Two runs on the same input are bit-identical.
#include "geom/eigen.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include <arpack/arpack.h>

#include "core/rng.h"
#include "core/timer.h"
#include "geom/cholmod_util.h"

#define EIGS_DEFAULT_TOL 1e-10
#define EIGS_SHIFT_REL 1e-6
#define EIGS_SHIFT_GROW 100.0
#define EIGS_MAX_TRIES 4
#define EIGS_START_SEED 0x5eed5eedULL
#define EIGS_TRUST 1e-6        // relative margin inside a band's farthest eigenvalue
#define EIGS_OVERLAP 4.0       // eigenvalues of overlap aimed for between bands
#define EIGS_DEFAULT_BAND 24   // band_nev default (tuned on FAUST_r, K = 128)
// Large meshes: a factorisation costs far more than ARPACK's work per band (164k vertices: 2.3 s
// against 6 ms at 5k), so fewer, wider bands. Measured with K = 50 (1 band against 3):
// 41k vertices 2.5 s against 3.8 s CPU, 164k 13.0 s against 17.4 s.
#define EIGS_LARGE_V 20000
#define EIGS_LARGE_BAND 64
#define EIGS_DENSE_MAX 800     // dense LAPACK below this many vertices
#define EIGS_ORTH_TOL 1e-12    // merge step when max|ΨᵀΨ - I| exceeds this...
#define EIGS_CHOL_TOL 1e-8     // ...Cholesky orthonormalisation up to this, Rayleigh-Ritz beyond

void geom_eigs_default_options(GeomEigsOptions *opt) {
    memset(opt, 0, sizeof *opt);
    opt->method = GEOM_EIGS_AUTO;
}

// ---------------------------------------------------------------------------------------------
// Large scratch buffers (the pool of accepted vectors, the Lanczos basis: several MB each) come
// from mmap with MAP_POPULATE: the kernel maps and zeroes all pages in one call instead of one
// page fault per 4 kB on first touch. On this VM a page fault costs ~15 µs: the ~5,000 faults
// of a cold call were ~80 ms of CPU time (a warm call takes ~110 ms). Falls back to malloc.

typedef struct BigBuf {
    double *p;
    size_t bytes;
    int mapped; // 1: munmap, 0: free
} BigBuf;

static int bigbuf_alloc(BigBuf *b, size_t count) {
    b->bytes = sizeof(double) * (count ? count : 1);
    void *m = mmap(NULL, b->bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
    if (m != MAP_FAILED) {
        b->p = m;
        b->mapped = 1;
        return 0;
    }
    b->p = malloc(b->bytes);
    b->mapped = 0;
    return b->p ? 0 : -1;
}

static void bigbuf_free(BigBuf *b) {
    if (b->p) {
        if (b->mapped) munmap(b->p, b->bytes);
        else free(b->p);
    }
    memset(b, 0, sizeof *b);
}

// ---------------------------------------------------------------------------------------------
// Accepted eigenpairs.

typedef struct Pool {
    int n, cap, count;
    double *lam; // (cap)
    double *psi; // (n, cap) column-major, ψ = M^{1/2} φ (storage in buf)
    BigBuf buf;
} Pool;

static int pool_init(Pool *p, int n, int cap) {
    p->n = n;
    p->cap = cap;
    p->count = 0;
    p->lam = malloc(sizeof(double) * (size_t)cap);
    if (bigbuf_alloc(&p->buf, (size_t)n * (size_t)cap)) return -1;
    p->psi = p->buf.p;
    return p->lam ? 0 : -1;
}
static void pool_free(Pool *p) {
    free(p->lam);
    bigbuf_free(&p->buf);
    memset(p, 0, sizeof *p);
}
static int pool_add(Pool *p, double lam, const double *psi) {
    if (p->count >= p->cap) {
        int cap = 2 * p->cap + 16;
        double *l = realloc(p->lam, sizeof(double) * (size_t)cap);
        if (!l) return -1;
        p->lam = l;
        BigBuf nb;
        if (bigbuf_alloc(&nb, (size_t)p->n * (size_t)cap)) return -1;
        memcpy(nb.p, p->psi, sizeof(double) * (size_t)p->n * (size_t)p->count);
        bigbuf_free(&p->buf);
        p->buf = nb;
        p->psi = nb.p;
        p->cap = cap;
    }
    p->lam[p->count] = lam;
    memcpy(p->psi + (size_t)p->count * p->n, psi, sizeof(double) * (size_t)p->n);
    p->count++;
    return 0;
}
// Removes every pair with λ ≥ s (keeps order).
static void pool_cut(Pool *p, double s) {
    int w = 0;
    for (int r = 0; r < p->count; r++) {
        if (p->lam[r] >= s) continue;
        if (w != r) {
            p->lam[w] = p->lam[r];
            memcpy(p->psi + (size_t)w * p->n, p->psi + (size_t)r * p->n, sizeof(double) * (size_t)p->n);
        }
        w++;
    }
    p->count = w;
}
static int pool_count_in(const Pool *p, double a, double b) {
    int c = 0;
    for (int r = 0; r < p->count; r++) c += p->lam[r] >= a && p->lam[r] < b;
    return c;
}

typedef struct IdxVal {
    double v;
    int i;
} IdxVal;
static int cmp_idxval(const void *a, const void *b) {
    const IdxVal *x = a, *y = b;
    if (x->v < y->v) return -1;
    if (x->v > y->v) return 1;
    return x->i - y->i;
}
static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

// ---------------------------------------------------------------------------------------------
// Solver context: one LDLᵀ factor at a time, statistics, scratch.

typedef struct Ctx {
    ShiftedSolver ss;
    int n, k;
    double tol;
    int verify, force_rr;
    GeomEigsStats *st;
    char why[512];
    // ARPACK workspace, grown on demand and reused by every run (fresh large mallocs per band
    // cost page faults that showed up as ~15% of the time in perf).
    int ws_ncv, ws_nev, ws_q;
    double *resid, *v, *workd, *workl, *dd, *tmp; // (V), (V, ncv), (3V), (ncv(ncv+8)), (nev), (q)
    int *select;                                       // (ncv)
    BigBuf vbuf;                                       // storage of v
    IdxVal *ord;                                       // (nev)
} Ctx;

static int ctx_workspace(Ctx *c, int nev, int ncv, int q) {
    const size_t n = (size_t)c->n;
    if (!c->resid) {
        c->resid = malloc(sizeof(double) * n);
        c->workd = malloc(sizeof(double) * 3 * n);
        if (!c->resid || !c->workd) return -1;
    }
    if (ncv > c->ws_ncv) {
        bigbuf_free(&c->vbuf);
        free(c->workl);
        free(c->select);
        c->v = bigbuf_alloc(&c->vbuf, n * (size_t)ncv) ? NULL : c->vbuf.p;
        c->workl = malloc(sizeof(double) * (size_t)ncv * (size_t)(ncv + 8));
        c->select = malloc(sizeof(int) * (size_t)ncv);
        if (!c->v || !c->workl || !c->select) return -1;
        c->ws_ncv = ncv;
    }
    if (nev > c->ws_nev) {
        free(c->dd);
        free(c->ord);
        c->dd = malloc(sizeof(double) * (size_t)nev);
        c->ord = malloc(sizeof(IdxVal) * (size_t)nev);
        if (!c->dd || !c->ord) return -1;
        c->ws_nev = nev;
    }
    if (q > c->ws_q) {
        free(c->tmp);
        c->tmp = malloc(sizeof(double) * (size_t)q);
        if (!c->tmp) return -1;
        c->ws_q = q;
    }
    return 0;
}

// ψ of the j-th (ascending) eigenvalue of the last arpack_run.
static const double *arpack_vec(const Ctx *c, int j) { return c->v + (size_t)c->ord[j].i * c->n; }

static void ctx_free_workspace(Ctx *c) {
    free(c->resid);
    bigbuf_free(&c->vbuf);
    free(c->workd);
    free(c->workl);
    free(c->dd);
    free(c->tmp);
    free(c->select);
    free(c->ord);
}

// Factor S - σI; *below = inertia (eigenvalues < σ). Returns 0, 1 (zero pivot), -1.
static int ctx_factor(Ctx *c, double sigma, int *below, DfmError *err) {
    double t0 = dfm_now_ms();
    int rc = shifted_solver_factor(&c->ss, sigma, err);
    c->st->ms_factor += dfm_now_ms() - t0;
    c->st->n_factor++;
    if (rc == 1) snprintf(c->why, sizeof c->why, "zero pivot factorising L - sigma*M at sigma = %g", sigma);
    if (rc == 0 && below) *below = shifted_solver_count_below(&c->ss);
    return rc;
}

// Deterministic ARPACK start vector (V).
static void start_vector(double *resid, int n) {
    Rng rng;
    rng_seed(&rng, EIGS_START_SEED);
    for (int i = 0; i < n; i++) resid[i] = 2.0 * rng_uniform(&rng) - 1.0;
}

// x ← (I - QQᵀ) x, Q (n, q) column-major orthonormal; tmp (q).
static void deflate(const double *Q, int n, int q, double *x, double *tmp) {
    if (q <= 0) return;
    cblas_dgemv(CblasColMajor, CblasTrans, n, q, 1.0, Q, n, x, 1, 0.0, tmp, 1);
    cblas_dgemv(CblasColMajor, CblasNoTrans, n, q, -1.0, Q, n, tmp, 1, 1.0, x, 1);
}

// One ARPACK run on OP = P (S - σI)^{-1} P (σ of the current factor, P = I - QQᵀ projecting
// out q accepted eigenvectors, q may be 0): the nev eigenvalues of S nearest σ outside span(Q).
// Outputs: d (nev) eigenvalues of S ascending; their ψ are arpack_vec(c, j) (valid until the
// next run; not copied, to save memory traffic).
// Returns 0, 1 for a retryable ARPACK failure (message in c->why), -1 on hard errors.
static int arpack_run(Ctx *c, int nev, int ncv, const double *Q, int q, double *d, DfmError *err) {
    const int n = c->n;
    if (ncv > n) ncv = n;
    if (ncv <= nev) {
        snprintf(c->why, sizeof c->why, "ARPACK needs ncv > nev (V = %d, nev = %d)", n, nev);
        return 1;
    }
    int lworkl = ncv * (ncv + 8);
    if (ctx_workspace(c, nev, ncv, q > 0 ? q : 1))
        return dfm_error_set(err, "eigensolver: out of memory (V = %d, ncv = %d)", n, ncv);
    double *resid = c->resid, *v = c->v, *workd = c->workd, *workl = c->workl, *dd = c->dd;
    double *tmp = c->tmp;
    int *select = c->select;
    IdxVal *ord = c->ord;
    int rc = 0;
    start_vector(resid, n);
    deflate(Q, n, q, resid, tmp);
    int iparam[11] = {0}, ipntr[11] = {0};
    iparam[0] = 1;   // exact shifts
    iparam[2] = 300; // max restarts
    iparam[6] = 3;   // shift-invert
    int ido = 0, info = 1;
    double t0 = dfm_now_ms(), tsolve = 0;
    for (;;) {
        dsaupd_c(&ido, "I", n, "LM", nev, c->tol, resid, ncv, v, n, iparam, ipntr, workd, workl, lworkl, &info);
        if (ido == -1 || ido == 1) {
            double ts = dfm_now_ms();
            double *x = workd + ipntr[0] - 1, *y = workd + ipntr[1] - 1;
            deflate(Q, n, q, x, tmp);
            if (shifted_solver_solve(&c->ss, x, y, 1, err)) {
                rc = -1;
                goto done;
            }
            deflate(Q, n, q, y, tmp);
            tsolve += dfm_now_ms() - ts;
            c->st->n_solves++;
        } else if (ido == 2) {
            memcpy(workd + ipntr[1] - 1, workd + ipntr[0] - 1, sizeof(double) * (size_t)n);
        } else {
            break;
        }
    }
    if (info != 0 || iparam[4] < nev) {
        snprintf(c->why, sizeof c->why,
                 "ARPACK dsaupd info = %d, %d of %d Ritz values converged after %d restarts (sigma = %g, ncv = %d)",
                 info, iparam[4], nev, iparam[2], c->ss.sigma, ncv);
        rc = 1;
        goto done;
    }
    // Ritz vectors written over the first nev Lanczos vectors (allowed by dseupd's
    // documentation for Z = V): no separate (V, nev) output buffer to touch.
    dseupd_c(1, "A", select, dd, v, n, c->ss.sigma, "I", n, "LM", nev, c->tol, resid, ncv, v, n, iparam, ipntr,
             workd, workl, lworkl, &info);
    if (info != 0) {
        snprintf(c->why, sizeof c->why, "ARPACK dseupd info = %d (sigma = %g)", info, c->ss.sigma);
        rc = 1;
        goto done;
    }
    for (int j = 0; j < nev; j++) {
        ord[j].v = dd[j];
        ord[j].i = j;
    }
    qsort(ord, (size_t)nev, sizeof *ord, cmp_idxval);
    for (int j = 0; j < nev; j++) d[j] = ord[j].v;
    c->st->ms_solve += tsolve;
    c->st->ms_arpack += dfm_now_ms() - t0 - tsolve;
done:
    return rc;
}

// Deficit repair for the window [a, b) that should hold `missing` more eigenvalues than the
// pool has: deflated run at the window's centre. Returns 0 (pool updated), 1, -1.
static int repair_window(Ctx *c, Pool *pool, double a, double b, int missing, DfmError *err) {
    const int n = c->n;
    int nev = missing + 2, ncv = 2 * nev + 20;
    if (ncv < 40) ncv = 40;
    if (pool->count + ncv >= n) {
        snprintf(c->why, sizeof c->why, "cannot repair %d missing eigenvalues in [%g, %g): problem too small", missing,
                 a, b);
        return 1;
    }
    int rc = ctx_factor(c, 0.5 * (a + b), NULL, err);
    if (rc) return rc;
    double *d = malloc(sizeof(double) * (size_t)nev);
    if (!d) return dfm_error_set(err, "eigensolver: out of memory");
    // Deflate against a snapshot: the pool grows below.
    int q = pool->count;
    rc = arpack_run(c, nev, ncv, pool->psi, q, d, err);
    if (rc == 0) {
        int added = 0;
        for (int j = 0; j < nev && added < missing; j++)
            if (d[j] >= a && d[j] < b) {
                if (pool_add(pool, d[j], arpack_vec(c, j))) {
                    rc = dfm_error_set(err, "eigensolver: out of memory");
                    break;
                }
                added++;
            }
        c->st->n_repairs++;
    }
    free(d);
    return rc;
}

// Checks that [a, b) holds exactly want eigenvalues of the pool; repairs a deficit once.
// Returns 0, 1 (mismatch: message in c->why), -1.
static int verify_window(Ctx *c, Pool *pool, double a, double b, int want, DfmError *err) {
    int have = pool_count_in(pool, a, b);
    // A single-vector Krylov run sees one vector per exactly multiple eigenvalue (in exact
    // arithmetic); each deflated repair finds at least one vector of every missing eigenspace,
    // so a few rounds recover multiplicities up to that many.
    for (int round = 0; have < want && round < 8; round++) {
        int rc = repair_window(c, pool, a, b, want - have, err);
        if (rc) return rc;
        int now = pool_count_in(pool, a, b);
        if (now == have) break; // no progress
        have = now;
    }
    if (have != want) {
        snprintf(c->why, sizeof c->why,
                 "eigenvalue count in [%.10g, %.10g) is %d, Sylvester inertia says %d (missed or duplicated eigenvalues)",
                 a, b, have, want);
        return 1;
    }
    return 0;
}

// Bands (band_nev ≥ k + 2 makes this the single run). Fills pool with at least k eigenpairs,
// verified complete below the k-th. Returns 0, 1 (retryable failure, c->why), -1.
static int eigs_bands(Ctx *c, Pool *pool, double sigma0, int band_nev, int ncv_opt, DfmError *err) {
    const int n = c->n, k = c->k;
    pool->count = 0;
    int below0 = 0;
    int rc = ctx_factor(c, sigma0, &below0, err);
    if (rc) return rc;
    if (below0 != 0) {
        snprintf(c->why, sizeof c->why,
                 "L - sigma*M has %d negative pivots at sigma = %g < 0: L is not positive semi-definite", below0,
                 sigma0);
        return 1;
    }
    int nev = band_nev < k + 2 ? band_nev : k + 2;
    if (nev > n - 2) nev = n - 2;
    int cap = nev > 8 ? nev : 8;
    double *d = malloc(sizeof(double) * (size_t)cap); // (nev) eigenvalues of the current band
    if (!d) return dfm_error_set(err, "eigensolver: out of memory");
#define NCV_FOR(nv) (ncv_opt > 0 ? (ncv_opt > (nv) + 1 ? ncv_opt : (nv) + 2) : 2 * (nv) + 1)
    rc = arpack_run(c, nev, NCV_FOR(nev), NULL, 0, d, err);
    if (rc) goto done;
    c->st->n_bands++;
    double prev_sigma = sigma0, prev_hi, prev_lo = 0;
    int prev_below = 0;
    {
        double r = d[nev - 1] - sigma0;
        prev_hi = sigma0 + r * (1.0 - EIGS_TRUST);
        for (int j = 0; j < nev; j++)
            if (d[j] < prev_hi && pool_add(pool, d[j], arpack_vec(c, j))) {
                rc = dfm_error_set(err, "eigensolver: out of memory");
                goto done;
            }
    }
    int band_count = pool->count, empty = 0;
    double rho = band_count / fmax(prev_hi - prev_lo, 1e-300);
    while (pool->count < k + 1) {
        // Density of the previous band (the last one that added eigenvalues) → next shift.
        if (band_count > 0) rho = band_count / fmax(prev_hi - prev_lo, 1e-300);
        int remaining = k + 1 - pool->count;
        int nb = band_nev;
        int need = 2 * (remaining + (int)EIGS_OVERLAP) + 4;
        if (need < nb) nb = need;
        if (nb > cap) nb = cap;
        if (nb > n - 2) nb = n - 2;
        double t_est = 0.45 * nb / rho;
        double sigma = prev_hi - EIGS_OVERLAP / rho + t_est;
        int below = 0, tries = 0;
        double lo_edge = 0, hi_edge = 0;
        for (;;) {
            rc = ctx_factor(c, sigma, &below, err);
            if (rc) goto done;
            rc = arpack_run(c, nb, NCV_FOR(nb), NULL, 0, d, err);
            if (rc) goto done;
            c->st->n_bands++;
            double r = 0;
            for (int j = 0; j < nb; j++) r = fmax(r, fabs(d[j] - sigma));
            double t = r * (1.0 - EIGS_TRUST);
            lo_edge = sigma - t;
            hi_edge = sigma + t;
            if (lo_edge < prev_hi - 0.5 / rho) break; // overlap with room for a gap
            if (++tries >= 3) {
                snprintf(c->why, sizeof c->why, "bands at sigma = %g and %g do not overlap", prev_sigma, sigma);
                rc = 1;
                goto done;
            }
            sigma -= (lo_edge - prev_hi) + 2.0 * EIGS_OVERLAP / rho;
        }
        // Split in the widest gap of the known eigenvalues inside [lo_edge, prev_hi].
        double *pts = malloc(sizeof(double) * ((size_t)pool->count + 2));
        if (!pts) {
            rc = dfm_error_set(err, "eigensolver: out of memory");
            goto done;
        }
        int np = 0;
        pts[np++] = lo_edge;
        for (int j = 0; j < pool->count; j++)
            if (pool->lam[j] > lo_edge && pool->lam[j] < prev_hi) pts[np++] = pool->lam[j];
        pts[np++] = prev_hi;
        qsort(pts, (size_t)np, sizeof(double), cmp_double);
        double best = -1, split = 0;
        for (int j = 0; j + 1 < np; j++)
            if (pts[j + 1] - pts[j] > best) {
                best = pts[j + 1] - pts[j];
                split = 0.5 * (pts[j] + pts[j + 1]);
            }
        free(pts);
        if (!(best > 1e-8 * fabs(split))) {
            snprintf(c->why, sizeof c->why, "no gap to join the bands at sigma = %g and %g", prev_sigma, sigma);
            rc = 1;
            goto done;
        }
        pool_cut(pool, split);
        int before = pool->count;
        for (int j = 0; j < nb; j++)
            if (d[j] >= split && d[j] < hi_edge && pool_add(pool, d[j], arpack_vec(c, j))) {
                rc = dfm_error_set(err, "eigensolver: out of memory");
                goto done;
            }
        band_count = pool->count - before;
        if (c->verify) {
            rc = verify_window(c, pool, prev_sigma, sigma, below - prev_below, err);
            if (rc) goto done;
        }
        prev_sigma = sigma;
        prev_below = below;
        prev_lo = split;
        prev_hi = hi_edge;
        // A band can add nothing when a big cluster sits just past the previous one (spheres):
        // move on from its trusted edge, a few times at most.
        if (band_count <= 0 && ++empty > 3) {
            snprintf(c->why, sizeof c->why, "bands up to sigma = %g added no eigenvalue", sigma);
            rc = 1;
            goto done;
        }
        if (band_count > 0) empty = 0;
    }
    if (c->verify) {
        // τ in the first real gap after the k-th eigenvalue (within the trusted range).
        double *srt = malloc(sizeof(double) * (size_t)pool->count);
        if (!srt) {
            rc = dfm_error_set(err, "eigensolver: out of memory");
            goto done;
        }
        memcpy(srt, pool->lam, sizeof(double) * (size_t)pool->count);
        qsort(srt, (size_t)pool->count, sizeof(double), cmp_double);
        // τ in the widest gap between the k-th known eigenvalue and the trusted edge: a gap
        // of the true spectrum (if eigenvalues were missed, the repair below fills them in).
        double tau = 0.5 * (srt[k - 1] + prev_hi), widest = prev_hi - srt[pool->count - 1];
        if (pool->count > k) tau = 0.5 * (srt[pool->count - 1] + prev_hi);
        for (int j = k - 1; j + 1 < pool->count; j++)
            if (srt[j + 1] - srt[j] > widest) {
                widest = srt[j + 1] - srt[j];
                tau = 0.5 * (srt[j] + srt[j + 1]);
            }
        free(srt);
        if (tau > prev_sigma) {
            int below = 0;
            rc = ctx_factor(c, tau, &below, err);
            if (rc) goto done;
            rc = verify_window(c, pool, prev_sigma, tau, below - prev_below, err);
            if (rc) goto done;
        }
    }
done:
#undef NCV_FOR
    free(d);
    return rc;
}

// ---------------------------------------------------------------------------------------------
// Merge and output.

// Sorts the pool and picks the k smallest: lam (k), cols[j] = ψ_j (pointers into the pool, no
// copy). If max|ΨᵀΨ - I| > EIGS_ORTH_TOL: up to EIGS_CHOL_TOL, R (k, k) col-major upper gets
// the Cholesky factor of ΨᵀΨ and *use_r = 1 (finish_output applies Ψ R⁻¹); beyond, Rayleigh-Ritz
// on span(Ψ) (S = M^{-1/2} L M^{-1/2}, values in ss->sval) replaces lam and Ψ, the new Ψ (n, k)
// in *rr (malloc'd, caller frees).
static int merge(Ctx *c, const SparseD *L, Pool *pool, double *lam, const double **cols, double **rr,
                 double *R, int *use_r, DfmError *err) {
    const int n = c->n, k = c->k;
    double t0 = dfm_now_ms();
    IdxVal *ord = malloc(sizeof(IdxVal) * (size_t)pool->count);
    const int np = pool->count;
    double *G = malloc(sizeof(double) * (size_t)k * k);    // (k, k) Gram matrix of the chosen
    double *Gp = malloc(sizeof(double) * (size_t)np * np); // (np, np) of the whole pool
    double *P = NULL;                                       // (n, k) Ψ, only for Rayleigh-Ritz
    int rc = 0;
    double *H = NULL, *SP = NULL, *W = NULL;
    *rr = NULL;
    *use_r = 0;
    if (!ord || !G || !Gp) {
        free(Gp);
        rc = dfm_error_set(err, "eigensolver: out of memory");
        goto done;
    }
    for (int j = 0; j < np; j++) {
        ord[j].v = pool->lam[j];
        ord[j].i = j;
    }
    qsort(ord, (size_t)np, sizeof *ord, cmp_idxval);
    for (int j = 0; j < k; j++) {
        lam[j] = ord[j].v;
        cols[j] = pool->psi + (size_t)ord[j].i * n;
    }
    // Gram matrix of the whole pool in place (BLAS-3, no copy of the vectors), then of the
    // chosen k: G = ΨᵀΨ (upper triangle).
    cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, np, n, 1.0, pool->psi, n, 0.0, Gp, np);
    double dev = 0;
    for (int j = 0; j < k; j++)
        for (int i = 0; i <= j; i++) {
            int a = ord[i].i, b = ord[j].i;
            double g = a <= b ? Gp[(size_t)b * np + a] : Gp[(size_t)a * np + b];
            G[(size_t)j * k + i] = g;
            dev = fmax(dev, fabs(g - (i == j)));
        }
    free(Gp);
    if (dev <= EIGS_ORTH_TOL && !c->force_rr) goto done;
    if ((dev <= EIGS_CHOL_TOL && c->force_rr != 1) || c->force_rr == 2) {
        // Slightly non-orthogonal (cross-band products ~1e-11): Cholesky orthonormalisation,
        // G = RᵀR, Ψ ← Ψ R⁻¹, applied by finish_output to the output rows in place (no copy of
        // Ψ). Moves each vector by O(dev), far below its own error; the Ritz values are kept.
        memcpy(R, G, sizeof(double) * (size_t)k * k);
        if (LAPACKE_dpotrf(LAPACK_COL_MAJOR, 'U', k, R, k) == 0) {
            for (int j = 0; j < k; j++) // dpotrf leaves the strict lower triangle as it was
                for (int i = j + 1; i < k; i++) R[(size_t)j * k + i] = 0.0;
            *use_r = 1;
            goto done;
        }
        // not positive definite: Rayleigh-Ritz below
    }
    // Contiguous copy of Ψ for BLAS-3.
    P = malloc(sizeof(double) * (size_t)n * k);
    *rr = P; // owned by the caller from here on
    if (!P) {
        rc = dfm_error_set(err, "eigensolver: out of memory");
        goto done;
    }
    for (int j = 0; j < k; j++) {
        memcpy(P + (size_t)j * n, cols[j], sizeof(double) * (size_t)n);
        cols[j] = P + (size_t)j * n;
    }
    // Rayleigh-Ritz: H = Ψᵀ S Ψ, H y = μ G y, Ψ ← Ψ Y.
    H = malloc(sizeof(double) * (size_t)k * k);
    SP = malloc(sizeof(double) * (size_t)n * k); // (n, k) S Ψ, then Ψ Y
    W = malloc(sizeof(double) * (size_t)k);
    if (!H || !SP || !W) {
        rc = dfm_error_set(err, "eigensolver: out of memory");
        goto done;
    }
    const double *sv = c->ss.sval;
    for (int j = 0; j < k; j++) {
        const double *x = P + (size_t)j * n;
        double *y = SP + (size_t)j * n;
        for (int i = 0; i < n; i++) {
            double acc = 0;
            for (int p = L->rowptr[i]; p < L->rowptr[i + 1]; p++) acc += sv[p] * x[L->colind[p]];
            y[i] = acc;
        }
    }
    cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, k, k, n, 1.0, P, n, SP, n, 0.0, H, k);
    for (int j = 0; j < k; j++) // symmetrise
        for (int i = 0; i < j; i++) {
            double a = 0.5 * (H[(size_t)j * k + i] + H[(size_t)i * k + j]);
            H[(size_t)j * k + i] = H[(size_t)i * k + j] = a;
        }
    int info = LAPACKE_dsygvd(LAPACK_COL_MAJOR, 1, 'V', 'U', k, H, k, G, k, W);
    if (info != 0) {
        rc = dfm_error_set(err, "eigensolver: Rayleigh-Ritz merge failed (LAPACK dsygvd info = %d)", info);
        goto done;
    }
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, n, k, k, 1.0, P, n, H, k, 0.0, SP, n);
    memcpy(lam, W, sizeof(double) * (size_t)k);
    memcpy(P, SP, sizeof(double) * (size_t)n * k);
done:
    c->st->ms_merge += dfm_now_ms() - t0;
    free(ord);
    free(G);
    free(H);
    free(SP);
    free(W);
    return rc;
}

// ψ columns (n each), values ascending → evecs (n, k) row-major φ = M^{-1/2} ψ (R⁻¹ applied on
// the right when R is not NULL), then canonical signs: the largest |φ_ij| of column j (lowest
// i on exact ties) made positive. Rows are written in blocks of 8 for locality.
static int finish_output(int n, int k, const double *mass, const double *lam, const double *const *cols,
                         const double *R, double *evals, double *evecs, DfmError *err) {
    double *isq = malloc(sizeof(double) * (size_t)n); // (V)
    double *amax = malloc(sizeof(double) * (size_t)k); // (k)
    double *sgn = malloc(sizeof(double) * (size_t)k); // (k)
    if (!isq || !amax || !sgn) {
        free(isq);
        free(amax);
        free(sgn);
        return dfm_error_set(err, "eigensolver: out of memory");
    }
    for (int i = 0; i < n; i++) isq[i] = 1.0 / sqrt(mass[i]);
    for (int i0 = 0; i0 < n; i0 += 8) {
        int i1 = i0 + 8 < n ? i0 + 8 : n;
        for (int j = 0; j < k; j++) {
            const double *col = cols[j];
            for (int i = i0; i < i1; i++) evecs[(size_t)i * k + j] = col[i] * isq[i];
        }
    }
    // evecs as a column-major (k, n) matrix is Φᵀ: Φ ← Φ R⁻¹ is Φᵀ ← R⁻ᵀ Φᵀ.
    if (R) cblas_dtrsm(CblasColMajor, CblasLeft, CblasUpper, CblasTrans, CblasNonUnit, k, n, 1.0, R, k, evecs, k);
    for (int j = 0; j < k; j++) {
        amax[j] = -1.0;
        sgn[j] = 1.0;
    }
    for (int i = 0; i < n; i++) {
        const double *row = evecs + (size_t)i * k;
        for (int j = 0; j < k; j++) {
            double a = fabs(row[j]);
            if (a > amax[j]) {
                amax[j] = a;
                sgn[j] = row[j] < 0 ? -1.0 : 1.0;
            }
        }
    }
    for (int i = 0; i < n; i++) {
        double *row = evecs + (size_t)i * k;
        for (int j = 0; j < k; j++) row[j] *= sgn[j];
    }
    for (int j = 0; j < k; j++) evals[j] = lam[j];
    free(isq);
    free(amax);
    free(sgn);
    return 0;
}

double geom_eigs_default_sigma(const SparseD *L, const double *mass) {
    double trl = 0, trm = 0;
    for (int i = 0; i < L->rows; i++) {
        trm += mass[i];
        for (int p = L->rowptr[i]; p < L->rowptr[i + 1]; p++)
            if (L->colind[p] == i) trl += L->val[p];
    }
    double scale = trl / trm;
    if (!(scale > 0) || !isfinite(scale)) scale = 1.0;
    return -EIGS_SHIFT_REL * scale;
}

// Small problems: dense S, LAPACK dsyevr for the k smallest.
// LAPACK wants W of N values and, when the k-th eigenvalue is repeated (symmetric meshes),
// its bisection (dstebz) may return more than IU − IL + 1 of them and fill as many columns of
// Z: both are sized for all n here, and the first k pairs are kept.
static int eigs_dense(const SparseD *L, const double *mass, int k, double *lam, double *psi, DfmError *err) {
    const int n = L->rows;
    double *A = calloc((size_t)n * n, sizeof(double));  // (n, n)
    double *w = malloc(sizeof(double) * (size_t)n);      // (n) eigenvalues found
    double *z = malloc(sizeof(double) * (size_t)n * n);  // (n, n) column-major eigenvectors found
    int *isuppz = malloc(sizeof(int) * 2 * (size_t)n);   // (2n)
    if (!A || !w || !z || !isuppz) {
        free(A), free(w), free(z), free(isuppz);
        return dfm_error_set(err, "eigensolver: out of memory (dense V = %d)", n);
    }
    for (int i = 0; i < n; i++)
        for (int p = L->rowptr[i]; p < L->rowptr[i + 1]; p++) {
            int j = L->colind[p];
            A[(size_t)j * n + i] = L->val[p] / sqrt(mass[i] * mass[j]);
        }
    int found = 0;
    int info = LAPACKE_dsyevr(LAPACK_COL_MAJOR, 'V', 'I', 'U', n, A, n, 0, 0, 1, k, 0.0, &found, w, z, n, isuppz);
    free(A);
    free(isuppz);
    if (info != 0 || found < k) {
        free(w), free(z);
        return dfm_error_set(err, "geom_eigs: dense LAPACK dsyevr failed (info = %d, %d of %d values)", info, found, k);
    }
    memcpy(lam, w, sizeof(double) * (size_t)k);
    memcpy(psi, z, sizeof(double) * (size_t)n * k);
    free(w), free(z);
    double scale = fmax(fabs(lam[k - 1]), fabs(lam[0]));
    if (lam[0] < -1e-9 * scale)
        return dfm_error_set(err, "geom_eigs: L is not positive semi-definite (smallest eigenvalue %g)", lam[0]);
    return 0;
}

int geom_eigs_ex(const SparseD *L, const double *mass, int k, double tol, const GeomEigsOptions *opt_in,
                 double *evals, double *evecs, GeomEigsStats *st_out, DfmError *err) {
    GeomEigsOptions opt;
    if (opt_in) opt = *opt_in;
    else geom_eigs_default_options(&opt);
    GeomEigsStats st_local;
    GeomEigsStats *st = st_out ? st_out : &st_local;
    memset(st, 0, sizeof *st);
    const int n = L->rows;
    if (n <= 0 || L->cols != n)
        return dfm_error_set(err, "geom_eigs: L must be square and non-empty (got %d x %d)", L->rows, L->cols);
    if (k < 1 || k > n - 1)
        return dfm_error_set(err, "geom_eigs: k = %d eigenpairs requested, need 1 <= k <= V - 1 = %d", k, n - 1);
    for (int i = 0; i < n; i++)
        if (!(mass[i] > 0) || !isfinite(mass[i]))
            return dfm_error_set(err, "geom_eigs: mass of vertex %d is %g, must be positive and finite", i, mass[i]);
    if (opt.sigma > 0)
        return dfm_error_set(err, "geom_eigs: the first shift must be negative (got sigma = %g)", opt.sigma);
    if (tol <= 0) tol = EIGS_DEFAULT_TOL;
    double t0 = dfm_now_ms();
    // Single-threaded BLAS inside: every BLAS call here is small (dgemv on V × ncv, ncv ≈ 50)
    // and the OpenMP build of OpenBLAS forks a team per call; measured on this 2-core machine
    // under load, 2 threads made the whole solve 10-15x slower (1.1-1.6 s against 0.16 s CPU
    // for FAUST_r, K = 128). OpenBLAS (OpenMP build) follows the calling thread's
    // omp_get_max_threads(), a per-thread setting, restored on return.
    const int omp_prev = omp_get_max_threads();
    if (omp_prev != 1) omp_set_num_threads(1);
    double *lam = malloc(sizeof(double) * (size_t)k);                 // (k)
    const double **cols = malloc(sizeof(double *) * (size_t)k);      // (k) ψ columns
    double *psi = NULL;                                               // (V, k) when owned here
    if (!lam || !cols) {
        free(lam);
        free(cols);
        return dfm_error_set(err, "geom_eigs: out of memory (V = %d, k = %d)", n, k);
    }
    int rc;
    Pool pool = {0};
    if (n <= EIGS_DENSE_MAX || (2 * k + 20 > n && n <= 4000)) {
        psi = malloc(sizeof(double) * (size_t)n * (size_t)k);
        rc = psi ? eigs_dense(L, mass, k, lam, psi, err) : dfm_error_set(err, "geom_eigs: out of memory");
        for (int j = 0; rc == 0 && j < k; j++) cols[j] = psi + (size_t)j * n;
        st->n_bands = 0;
        if (rc == 0) rc = finish_output(n, k, mass, lam, cols, NULL, evals, evecs, err);
    } else {
        Ctx c;
        memset(&c, 0, sizeof c);
        c.n = n;
        c.k = k;
        c.tol = tol;
        c.verify = !opt.skip_verify;
        c.force_rr = opt.force_rr;
        c.st = st;
        double ta = dfm_now_ms();
        rc = shifted_solver_init(&c.ss, L, mass, 0, err);
        st->ms_analyze = dfm_now_ms() - ta;
        double sigma0 = opt.sigma != 0 ? opt.sigma : geom_eigs_default_sigma(L, mass);
        int band_nev = opt.band_nev > 0 ? opt.band_nev : n >= EIGS_LARGE_V ? EIGS_LARGE_BAND : EIGS_DEFAULT_BAND;
        int pool_cap = k + (band_nev > k + 2 ? k + 2 : band_nev) + 24;
        if (rc == 0 && pool_init(&pool, n, pool_cap)) rc = dfm_error_set(err, "geom_eigs: out of memory");
        int single = 1;
        double sigma = sigma0;
        if (rc == 0 && opt.method != GEOM_EIGS_ARPACK && band_nev < k + 2) {
            rc = eigs_bands(&c, &pool, sigma0, band_nev, opt.ncv, err);
            single = rc == 1 && opt.method == GEOM_EIGS_AUTO;
            st->fell_back = single;
            if (single) rc = 0;
        }
        // The single run, with larger shifts on failure.
        if (rc == 0 && single)
            for (int attempt = 0; attempt < EIGS_MAX_TRIES; attempt++) {
                if (attempt > 0) st->retries++;
                sigma = sigma0 * pow(EIGS_SHIFT_GROW, attempt);
                rc = eigs_bands(&c, &pool, sigma, k + 2, opt.ncv, err);
                if (rc != 1) break;
            }
        st->sigma = sigma;
        double *R = malloc(sizeof(double) * (size_t)k * k); // (k, k)
        int use_r = 0;
        if (!R && rc == 0) rc = dfm_error_set(err, "geom_eigs: out of memory");
        if (rc == 0) rc = merge(&c, L, &pool, lam, cols, &psi, R, &use_r, err);
        if (rc == 0) rc = finish_output(n, k, mass, lam, cols, use_r ? R : NULL, evals, evecs, err);
        else if (rc == 1 && !single)
            rc = dfm_error_set(err, "geom_eigs: band-by-band solve failed (V = %d, k = %d): %s; use GEOM_EIGS_AUTO",
                               n, k, c.why);
        else if (rc == 1)
            rc = dfm_error_set(err,
                               "geom_eigs: no eigenbasis (V = %d, k = %d) after %d shifts down to sigma = %g: %s; "
                               "check the mesh (degenerate or disconnected parts) or lower k",
                               n, k, EIGS_MAX_TRIES, sigma, c.why);
        free(R);
        pool_free(&pool);
        ctx_free_workspace(&c);
        shifted_solver_free(&c.ss);
    }
    free(lam);
    free(cols);
    free(psi);
    if (omp_prev != 1) omp_set_num_threads(omp_prev);
    st->ms_total = dfm_now_ms() - t0;
    return rc;
}

int geom_eigs(const SparseD *L, const double *mass, int k, double tol, double *evals, double *evecs,
              DfmError *err) {
    return geom_eigs_ex(L, mass, k, tol, NULL, evals, evecs, NULL, err);
}
