// The wavelet-transform functional-map (WTFM) layer (Liu, Xu, Yan, Hu, Liu, Li, "WTFM Layer:
// An Effective Map Extractor for Unsupervised Shape Correspondence", CGF / PG 2022; seed
// paper 004, its Eqs. 2-8) as one autograd op, beside the plain layer (fmap_layer.h).
//
// Direction and inputs as fmap_layer: A = Φ_xᵀM_xF_x (kx, P), B = Φ_yᵀM_yF_y (ky, P), and C_xy
// (ky, kx) with C A ≈ B. The layer asks C to preserve the spectral manifold wavelet transform
// of the features at every scale s instead of the features alone.
//
// ---- Derivation: filtering is products of small matrices ----
// The SMWT of a function f on x at scale s (paper Eq. 3) is W_s f = Φ g(sΛ) Φ⁺ f, so its
// spectral coefficients are Ŵ_x,s = Φ_x⁺ W_s F_x = G_x,s A with the diagonal (kx, kx) matrix
// G_x,s = diag(g_s(λ^x_1..kx)) (paper Eq. 4; likewise Ŵ_y,s = G_y,s B). The filters g_s are the
// Meyer tight frame of wavelet.h, each shape's bands relative to its own λ_max = λ_k (the
// authors' choice), nf = fmap.wtfm_scales of them. The layer's problem (paper Eq. 5-6) is
//     min_C Σ_s ‖C G_x,s A − G_y,s B‖²_F (+ μ Σ_ij D_ij C_ij², the plain layer's mask term).
// Everything reduces to k×k and k×P products through one identity: for diagonal G, G' and
// any matrix M, Σ_s G'_s M G_s = M ∘ K with the fixed kernel K[i][j] = Σ_s g'_s(λ_i) g_s(λ_j)
// (wavelet.h, fmap_wavelet_kernel). Two closed forms follow.
//
// (1) WTFM_SOLVE_PAPER, the paper's Eq. 8 (the default). Assume the constraints are exactly
// satisfiable, C G_x,s A = G_y,s B for every s (Eq. 7). Right-multiplying by Aᵀ(AAᵀ)⁻¹ gives
// C G_x,s = G_y,s C_0 with C_0 = B Aᵀ(AAᵀ)⁻¹, the plain least-squares map; right-multiplying
// by G_x,s and summing over s: C Σ_s G_x,s² = Σ_s G_y,s C_0 G_x,s, i.e.
//     C = (C_0 ∘ K_yx) ⊘ (1 d_xᵀ),   K_yx[i][j] = Σ_s g_s(λ^y_i) g_s(λ^x_j),  d_x[j] = Σ_s g_s(λ^x_j)²,
// and d_x = 1 for a Parseval frame (the paper drops it; we keep the division, exact for any
// bank). So the paper's layer is the plain map followed by a fixed entrywise mask: K_yx ≤ 1
// (Cauchy-Schwarz), ≈ 1 where λ^y_i and λ^x_j fall in the same bands and exactly 0 where
// their bands do not overlap (eigenvalue ratio ≳ 4) — it removes the couplings between
// distant frequencies, much as the Laplacian commutativity mask penalises them. With μ > 0,
// C_0 is the plain layer's regularised solve (that is how the regulariser enters here), so
// with nf = 1 (K = 1, d = 1) this mode is exactly fmap_layer. The authors' code computes C_0
// by unregularised least squares (μ = 0; needs P ≥ k and full-rank features).
// This is the minimiser of Eq. 5 only when Eq. 7 holds exactly (e.g. the isometric copy
// below); for inconsistent constraints it is not.
//
// (2) WTFM_SOLVE_LSTSQ, the exact minimiser of Eq. 5 (with the mask term). Setting the
// gradient to zero, 2 C Σ_s G_x,s AAᵀ G_x,s − 2 Σ_s G_y,s BAᵀ G_x,s + 2μ (D ∘ C) = 0, and by the
// identity, row i of C solves
//     ((AAᵀ) ∘ K_xx + μ diag(D_i)) c_i = ((BAᵀ) ∘ K_yx)_iᵀ,   K_xx[j][l] = Σ_s g_s(λ^x_j) g_s(λ^x_l),
// the plain layer's row systems with the Gram matrix and the right-hand sides filtered
// (fmap_solve_rows_filtered; K_xx is a Gram matrix with diagonal d_x > 0, so the filtered
// system stays definite, Schur's product theorem). The backward is the plain layer's
// implicit differentiation with the same Hadamard factors (derivation in fmap_solve.c). With
// nf = 1 it is again exactly fmap_layer; it equals the plain layer on the stacked filtered
// features [G_x,1 A … G_x,nf A] (the test checks this independently).
//
// Both modes recover an exact isometry: for an isometric copy (equal spectra; the map C*
// block-diagonal over eigenspaces, so G_y,s C* = C* G_x,s) with B = C* A and P ≥ k, both
// return C* (tests/fmap/test_wtfm_layer_f64.c, on a permuted mesh).
//
// Backward of (1): ∂ℓ/∂C_0 = (∂ℓ/∂C ∘ K_yx) ⊘ (1 d_xᵀ), then the plain layer's backward.
// Cost: the plain layer's plus O(nf k²) for the kernels and O(k²) entrywise products.
// Precision: double inside, whatever `real` is (as fmap_layer).
// Errors (sticky, g->err, NULL returned): those of fmap_layer, nf out of range, λ_max ≤ 0 (a
// zero spectrum has no bands).
#ifndef DFM_FMAP_WTFM_LAYER_H
#define DFM_FMAP_WTFM_LAYER_H

#include "autograd/graph.h"
#include "autograd/tensor.h"
#include "fmap/ops/fmap_layer.h"

typedef enum WtfmSolve {
    WTFM_SOLVE_PAPER = 0,  // Eq. 8: the plain map filtered entrywise, (C_0 ∘ K_yx) ⊘ d_x
    WTFM_SOLVE_LSTSQ = 1,  // the exact minimiser of Σ_s ‖C Ŵ_x,s − Ŵ_y,s‖² (+ μ mask term)
} WtfmSolve;

// "paper" / "lstsq" / "?".
const char *wtfm_solve_name(WtfmSolve s);

typedef struct WtfmLayerOptions {
    FmapLayerOptions fm;  // k, mu (≥ 0; 0 = no regulariser, as the paper), mask, gamma, threads
    int n_scales;         // nf ≥ 1 filters (the paper: 5 on humans, 1 on SMAL)
    WtfmSolve solve;
} WtfmLayerOptions;

// The plain layer's defaults with μ = 0 (the paper's layer has no regulariser), nf = 5,
// the paper's solve.
WtfmLayerOptions wtfm_layer_default_options(void);

extern const OpDesc OP_WTFM_LAYER;  // its tape entries (op.h)

// Inputs:  a (kx, P), b (ky, P) tensors; evals_x, evals_y (≥ k each) constant ascending
//          eigenvalues (copied). With opt.fm.k > 0 the first k rows are used (as fmap_layer).
// Outputs: C_xy (ky, kx); differentiable in a and b.
Tensor *wtfm_layer(Graph *g, Tensor *a, Tensor *b, const double *evals_x, const double *evals_y,
                   WtfmLayerOptions opt);

// Both directions (C_yx = wtfm_layer(b, a, evals_y, evals_x)); either output may be NULL.
// Returns 0, or -1 with g->err set.
int wtfm_layer_both(Graph *g, Tensor *a, Tensor *b, const double *evals_x, const double *evals_y,
                    WtfmLayerOptions opt, Tensor **cxy, Tensor **cyx);

#endif
