#include "fmap/fmap_solve.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

const char *fmap_mask_name(FmapMaskKind kind) {
    switch (kind) {
    case FMAP_MASK_LAPLACIAN: return "laplacian";
    case FMAP_MASK_RESOLVENT: return "resolvent";
    }
    return "?";
}

static double clamp0(double x) { return x > 0.0 ? x : 0.0; }

void fmap_mask_build(double *mask, FmapMaskKind kind, const double *evals_x, const double *evals_y,
                     int kx, int ky, double gamma) {
    if (kind == FMAP_MASK_LAPLACIAN) {
        for (int i = 0; i < ky; i++)
            for (int j = 0; j < kx; j++) {
                double d = evals_y[i] - evals_x[j];
                mask[(size_t)i * kx + j] = d * d;
            }
        return;
    }
    // Resolvent (Ren, Panine, Wonka, Ovsjanikov, SGP 2019; ULRSSM's mask): the commutativity
    // penalty ‖C R(Λ_x) − R(Λ_y) C‖² with R(λ) = 1/(ℓ − i) = (ℓ + i)/(ℓ² + 1), ℓ = (λ/s)^γ,
    // is Σ_ij |R(λ^y_i) − R(λ^x_j)|² C_ij²: the mask is that squared complex difference.
    double s = 0.0;
    for (int j = 0; j < kx; j++) s = fmax(s, evals_x[j]);
    for (int i = 0; i < ky; i++) s = fmax(s, evals_y[i]);
    if (!(s > 0.0)) s = 1.0;  // all-zero spectrum: the mask is 0 anyway
    for (int i = 0; i < ky; i++) {
        double ly = pow(clamp0(evals_y[i]) / s, gamma);
        double rey = ly / (ly * ly + 1.0), imy = 1.0 / (ly * ly + 1.0);
        for (int j = 0; j < kx; j++) {
            double lx = pow(clamp0(evals_x[j]) / s, gamma);
            double rex = lx / (lx * lx + 1.0), imx = 1.0 / (lx * lx + 1.0);
            double dr = rey - rex, di = imy - imx;
            mask[(size_t)i * kx + j] = dr * dr + di * di;
        }
    }
}

// A factor is rejected as "not numerically positive definite" when a pivot is below this
// fraction of the largest diagonal entry of S_i: the solve would then amplify round-off by
// more than ~1e13 and return garbage rather than fail. dpotrf itself only rejects pivots ≤ 0
// (or NaN).
#define FMAP_PIVOT_RTOL 1e-13

// threads = 0 (auto) uses the OpenMP loop only when ky·kx³ exceeds this (k ≳ 100 for square
// maps). Measured here (2 shared cores, load 7-16): k = 50 forward 0.36 ms on one thread vs
// 1.05 ms on two (a gradient-check run 6.5 s vs 150 s); k = 80 6 ms vs 57 ms. Below tens of
// ms of work, waking and spinning OpenMP workers beside OpenBLAS costs more than it saves.
#define FMAP_PARALLEL_FLOPS 1e8

static int row_threads(int threads, int kx, int ky) {
    if (threads > 0) return threads;
    return (double)ky * kx * kx * kx > FMAP_PARALLEL_FLOPS ? omp_get_max_threads() : 1;
}

int fmap_solve_rows(double *c, double *factors, const double *a, int lda, const double *b, int ldb,
                    const double *mask, double mu, int kx, int ky, int p, int threads, int *bad_row) {
    return fmap_solve_rows_filtered(c, factors, a, lda, b, ldb, NULL, NULL, mask, mu, kx, ky, p, threads, bad_row);
}

int fmap_solve_rows_filtered(double *c, double *factors, const double *a, int lda, const double *b, int ldb,
                             const double *kxx, const double *kyx, const double *mask, double mu, int kx, int ky,
                             int p, int threads, int *bad_row) {
    if (bad_row) *bad_row = -1;
    size_t kk = (size_t)kx * kx;
    double *scratch = NULL;
    if (!factors) {
        scratch = malloc(sizeof(double) * kk * (size_t)ky);
        if (!scratch) return -1;
        factors = scratch;
    }
    double *gram = malloc(sizeof(double) * kk);  // (kx, kx) A Aᵀ, upper triangle row-major
    if (!gram) {
        free(scratch);
        return -1;
    }
    // Row-major upper == column-major lower, which is what dpotrf('L') reads.
    cblas_dsyrk(CblasRowMajor, CblasUpper, CblasNoTrans, kx, p, 1.0, a, lda, 0.0, gram, kx);
    // Right-hand sides: row i of R = B Aᵀ (ky, kx) is (A b_iᵀ)ᵀ; solved in place in c.
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, ky, kx, p, 1.0, b, ldb, a, lda, 0.0, c, kx);
    if (kxx)  // (A Aᵀ) ∘ K_xx, upper triangle
        for (int r = 0; r < kx; r++)
            for (int s = r; s < kx; s++) gram[(size_t)r * kx + s] *= kxx[(size_t)r * kx + s];
    if (kyx)  // (B Aᵀ) ∘ K_yx
        for (size_t e = 0; e < (size_t)ky * kx; e++) c[e] *= kyx[e];

    int first_bad = ky;  // smallest failing row (ky = none)
    int nth = row_threads(threads, kx, ky);
#pragma omp parallel for schedule(static) reduction(min : first_bad) num_threads(nth) if (nth > 1)
    for (int i = 0; i < ky; i++) {
        double *s = factors + (size_t)i * kk;  // (kx, kx) column-major, lower
        memcpy(s, gram, sizeof(double) * kk);
        double dmax = 0.0;
        for (int j = 0; j < kx; j++) {
            s[(size_t)j * kx + j] += mu * mask[(size_t)i * kx + j];
            dmax = fmax(dmax, s[(size_t)j * kx + j]);
        }
        lapack_int info = LAPACKE_dpotrf_work(LAPACK_COL_MAJOR, 'L', kx, s, kx);
        int ok = info == 0 && dmax > 0.0 && isfinite(dmax);
        for (int j = 0; ok && j < kx; j++) {
            double piv = s[(size_t)j * kx + j];
            if (!(piv * piv > FMAP_PIVOT_RTOL * dmax)) ok = 0;
        }
        if (!ok) {
            if (i < first_bad) first_bad = i;
            continue;
        }
        LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', kx, 1, s, kx, c + (size_t)i * kx, kx);
    }
    free(gram);
    free(scratch);
    if (first_bad < ky) {
        if (bad_row) *bad_row = first_bad;
        return -1;
    }
    return 0;
}

// Backward by implicit differentiation.
//
// Row i satisfies S_i c_i = A b_iᵀ with S_i = A Aᵀ + μ diag(D_i) (D constant). Differentiate:
//     dS_i c_i + S_i dc_i = dA b_iᵀ + A db_iᵀ,   dS_i = dA Aᵀ + A dAᵀ,
// so  dc_i = S_i⁻¹ (dA b_iᵀ + A db_iᵀ − dA Aᵀ c_i − A dAᵀ c_i).
// With g_i = ∂ℓ/∂c_i and h_i = S_i⁻¹ g_i (S_i symmetric, so g_iᵀ S_i⁻¹ = h_iᵀ):
//     dℓ = Σ_i h_iᵀ dA b_iᵀ + h_iᵀ A db_iᵀ − h_iᵀ dA (Aᵀ c_i) − c_iᵀ dA (Aᵀ h_i)
// and reading off ⟨·, dA⟩ and ⟨·, db_i⟩ (using xᵀ dA y = ⟨x yᵀ, dA⟩):
//     ∂ℓ/∂b_i = (Aᵀ h_i)ᵀ = h_iᵀ A
//     ∂ℓ/∂A  = Σ_i h_i b_i − h_i c_iᵀ A − c_i h_iᵀ A.
// Stacking h_iᵀ as the rows of H (ky, kx) (like c_iᵀ in C and b_i in B):
//     ∂ℓ/∂B = H A,    ∂ℓ/∂A = Hᵀ B − (Hᵀ C + Cᵀ H) A.
// This is the formula of docs/math.md §3; tests/fmap/test_fmap_layer_f64.c checks it against
// central differences. The h_i reuse the forward's Cholesky factors (two triangular solves
// each), so backward costs two small GEMMs plus ky·kx² flops.
int fmap_solve_rows_backward(double *ga, int ldga, double *gb, int ldgb, const double *factors,
                             const double *a, int lda, const double *b, int ldb, const double *c,
                             const double *gc, int kx, int ky, int p, int threads) {
    return fmap_solve_rows_filtered_backward(ga, ldga, gb, ldgb, factors, a, lda, b, ldb, NULL, NULL, c, gc, kx, ky,
                                             p, threads);
}

// With the kernels (fmap_solve_rows_filtered): S_i = (A Aᵀ) ∘ K_xx + μ diag(D_i) and the
// right-hand sides R = (B Aᵀ) ∘ K_yx. The same steps give ∂ℓ/∂R = H and
// ∂ℓ/∂(A Aᵀ ∘ K_xx) = −Hᵀ C, and through the Hadamard products (⟨X, Y ∘ K⟩ = ⟨X ∘ K, Y⟩):
//     ∂ℓ/∂B = (H ∘ K_yx) A,    ∂ℓ/∂A = (H ∘ K_yx)ᵀ B − ((Hᵀ C + Cᵀ H) ∘ K_xx) A
// (K_xx symmetric), which is the formula above when both kernels are all ones.
int fmap_solve_rows_filtered_backward(double *ga, int ldga, double *gb, int ldgb, const double *factors,
                                      const double *a, int lda, const double *b, int ldb, const double *kxx,
                                      const double *kyx, const double *c, const double *gc, int kx, int ky, int p,
                                      int threads) {
    size_t kk = (size_t)kx * kx;
    double *h = malloc(sizeof(double) * (size_t)ky * kx);  // (ky, kx) rows h_iᵀ
    double *t = malloc(sizeof(double) * kk);               // (kx, kx) Hᵀ C + Cᵀ H
    if (!h || !t) {
        free(h);
        free(t);
        return -1;
    }
    memcpy(h, gc, sizeof(double) * (size_t)ky * kx);
    int nth = row_threads(threads, kx, ky);
#pragma omp parallel for schedule(static) num_threads(nth) if (nth > 1)
    for (int i = 0; i < ky; i++)
        LAPACKE_dpotrs_work(LAPACK_COL_MAJOR, 'L', kx, 1, factors + (size_t)i * kk, kx,
                            h + (size_t)i * kx, kx);
    if (ga) {
        // t = Hᵀ C + (Hᵀ C)ᵀ. One small GEMM and a symmetrisation rather than dsyr2k: OpenBLAS
        // threads dsyr2k even at k = 30, and on the shared, loaded cores that cost a median of
        // 4 µs but a 95th percentile of 22 ms (the wait for the second thread to be scheduled).
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, kx, kx, ky, 1.0, h, kx, c, kx, 0.0, t, kx);
        for (int r = 0; r < kx; r++)
            for (int s = 0; s <= r; s++) {
                double v = t[(size_t)r * kx + s] + t[(size_t)s * kx + r];
                if (kxx) v *= kxx[(size_t)r * kx + s];
                t[(size_t)r * kx + s] = t[(size_t)s * kx + r] = v;
            }
    }
    if (kyx)  // H ∘ K_yx, for the right-hand-side terms
        for (size_t e = 0; e < (size_t)ky * kx; e++) h[e] *= kyx[e];
    if (gb)
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, ky, p, kx, 1.0, h, kx, a, lda, 1.0,
                    gb, ldgb);
    if (ga) {
        cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, kx, p, ky, 1.0, h, kx, b, ldb, 1.0, ga,
                    ldga);
        cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, kx, p, kx, -1.0, t, kx, a, lda, 1.0,
                    ga, ldga);
    }
    free(h);
    free(t);
    return 0;
}
