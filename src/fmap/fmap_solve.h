// The regularised functional-map solve of GeomFmaps (Donati, Sharma, Ovsjanikov, CVPR
// 2020), in double: the batched row systems, their masks and the implicit-differentiation
// backward. Shared by the differentiable FM layer (fmap/ops/fmap_layer.h) and the axiomatic
// pipeline (`dfm match`).
//
// Direction: C_xy takes coefficients on x to coefficients on y, C_xy A ≈ B, with
// A = Φ_xᵀM_xF_x (kx, P) and B = Φ_yᵀM_yF_y (ky, P). C_xy minimises
//     ‖C A − B‖²_F + μ Σ_ij D_ij C_ij²,
// which decouples by rows: for row i (one per y basis function),
//     S_i c_i = A b_iᵀ,   S_i = A Aᵀ + μ diag(D_i)   (kx, kx), SPD when the features or the
// mask make it so. We form A Aᵀ and B Aᵀ once (two GEMMs), then the ky matrices S_i, and
// Cholesky-factorise and solve them row by row with LAPACK, optionally in an OpenMP loop
// (OpenBLAS runs single-threaded inside the parallel region).
//
// Threads (`threads` argument): 0 = auto: one thread unless ky·kx³ > 1e8 (k ≳ 100); 1 = one
// thread; n > 1 = an OpenMP loop over rows with up to n threads. Why auto is so reluctant:
// measured on the 2 shared, loaded cores of the dev machine, k = 80 forward took 6 ms on one
// thread and 57 ms with two (OMP_WAIT_POLICY=passive: 8 ms): the OpenMP workers' spin-wait
// and scheduling delays cost far more than the ~3 ms the second core could save. The result
// does not depend on the thread count (rows are independent).
#ifndef DFM_FMAP_FMAP_SOLVE_H
#define DFM_FMAP_FMAP_SOLVE_H

#include <stddef.h>

typedef enum FmapMaskKind {
    // D_ij = (λ^y_i − λ^x_j)², the eigenvalues as given (GeomFmaps, unit-area shapes).
    FMAP_MASK_LAPLACIAN = 0,
    // Resolvent mask (Ren, Panine, Wonka, Ovsjanikov, "Structured regularization of functional
    // map computations", CGF / SGP 2019; the form used by ULRSSM, Cao, Roetzer, Bernard,
    // SIGGRAPH 2023): commutativity with the resolvent R(Δ) = (Δ^γ − i)⁻¹ instead of Δ.
    // Eigenvalues divided by s = max(max λ^x, max λ^y) (over the k given), then
    //   ℓ = (λ/s)^γ,  R = 1/(ℓ − i) = re + i·im,  re = ℓ/(ℓ² + 1),  im = 1/(ℓ² + 1),
    //   D_ij = (re(ℓ^y_i) − re(ℓ^x_j))² + (im(ℓ^y_i) − im(ℓ^x_j))².
    // γ = 0.5 is the published default. Bounded in [0, 2], so μ is on a different scale
    // than for the Laplacian mask (ULRSSM uses μ = 100).
    FMAP_MASK_RESOLVENT = 1,
} FmapMaskKind;

// "laplacian" / "resolvent" / "?".
const char *fmap_mask_name(FmapMaskKind kind);

// Inputs:  evals_x (kx), evals_y (ky) ascending eigenvalues (negative round-off such as
//          −1e-13 is clamped to 0); gamma > 0 (resolvent only, ignored otherwise).
// Outputs: mask (ky, kx) row-major, caller-allocated: D_ij penalises C_xy[i][j].
void fmap_mask_build(double *mask, FmapMaskKind kind, const double *evals_x, const double *evals_y,
                     int kx, int ky, double gamma);

// Forward. For every row i of C (ky, kx): (A Aᵀ + mu diag(mask[i, :])) c_i = A b_iᵀ.
// Inputs:  a (kx, p) row-major with leading dimension lda ≥ p; b (ky, p), ldb ≥ p;
//          mask (ky, kx); mu ≥ 0. p ≥ 1 (p < kx is fine when the mask keeps S_i definite).
//          threads as above.
// Outputs: c (ky, kx) row-major; factors (ky, kx, kx) or NULL: the lower Cholesky factor
//          of each S_i, column-major kx×kx (only the lower triangle is meaningful) — keep it
//          for fmap_solve_rows_backward.
// Returns 0; or -1 when some S_i is not (numerically) positive definite: *bad_row (may be
// NULL) gets the smallest such i and c is unspecified. Also -1 with *bad_row = -1 when
// malloc fails (factors == NULL needs ky·kx² doubles of scratch).
int fmap_solve_rows(double *c, double *factors, const double *a, int lda, const double *b, int ldb,
                    const double *mask, double mu, int kx, int ky, int p, int threads, int *bad_row);

// Backward by implicit differentiation (derivation in fmap_solve.c).
// Inputs:  factors, a, b, c exactly as produced / used by fmap_solve_rows (a with lda,
//          b with ldb); gc (ky, kx) = ∂ℓ/∂C.
// Outputs: ga (kx, p) with leading dimension ldga, gb (ky, p) with ldgb: ACCUMULATED (+=)
//          ∂ℓ/∂A and ∂ℓ/∂B. Either may be NULL (not needed).
// Returns 0, or -1 when malloc of the (ky, kx) + (kx, kx) scratch fails.
int fmap_solve_rows_backward(double *ga, int ldga, double *gb, int ldgb, const double *factors,
                             const double *a, int lda, const double *b, int ldb, const double *c,
                             const double *gc, int kx, int ky, int p, int threads);

// The same systems with the Gram matrix and the right-hand sides filtered entrywise by fixed
// kernels (the multiscale constraints of the WTFM layer, wtfm_layer.h):
//     ((A Aᵀ) ∘ K_xx + mu diag(mask[i, :])) c_i = ((B Aᵀ) ∘ K_yx)_iᵀ.
// Inputs:  as fmap_solve_rows, plus kxx (kx, kx) symmetric (only its upper triangle is read)
//          and kyx (ky, kx), either NULL for all ones (NULL, NULL is fmap_solve_rows).
//          For S_i to be definite, K_xx must be positive semidefinite with a positive diagonal
//          (a Gram matrix of the filter responses is; Schur's product theorem).
// Outputs / returns: as fmap_solve_rows.
int fmap_solve_rows_filtered(double *c, double *factors, const double *a, int lda, const double *b, int ldb,
                             const double *kxx, const double *kyx, const double *mask, double mu, int kx, int ky,
                             int p, int threads, int *bad_row);

// Backward of fmap_solve_rows_filtered (derivation in fmap_solve.c), with the same kernels.
// Outputs: ga, gb ACCUMULATED as in fmap_solve_rows_backward.
int fmap_solve_rows_filtered_backward(double *ga, int ldga, double *gb, int ldgb, const double *factors,
                                      const double *a, int lda, const double *b, int ldb, const double *kxx,
                                      const double *kyx, const double *c, const double *gc, int kx, int ky, int p,
                                      int threads);

#endif
