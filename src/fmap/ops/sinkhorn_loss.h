// The WTFM paper's unsupervised loss (seed paper 004, §4.3, Eq. 10): the alignment error of
// the spectral embeddings of two shapes through the soft correspondence of entropic optimal
// transport, as one fused autograd op.
//
// C_xy (ky, kx) takes coefficients on x to y (C A_x ≈ A_y). A point v of x has the spectral
// embedding Φ_x(v) (its delta function's coefficients up to the mass); C carries it to
// u_v = C Φ_x(v)ᵀ, which for a good map lies on the embedding Φ_y(w) of its partner w: the
// rows of Φ_x Cᵀ and of Φ_y are two point clouds to align (the nearest-neighbour point map of
// pointmap.h is the hard version). The paper's loss (Eq. 10) is min_P ‖Φ_x Cᵀ − P Φ_y‖²_F
// over correspondences P, made differentiable by entropic OT (Cuturi 2013). On vertex
// samples S_x (n_x) and S_y (n_y):
//     U = Φ_x[S_x, :kx] Cᵀ (n_x, ky),   V = Φ_y[S_y, :ky] (n_y, ky),
//     D_ij = ‖V_i − U_j‖² (n_y, n_x),   ε_D = ε · mean(D),   Z = −D / ε_D,
//     P = sinkhorn(Z, T iterations)  (n_y, n_x), row-stochastic: a soft map y → x (sinkhorn.h),
//     L = (1/n_y) Σ_i ‖V_i − (P U)_i‖².
// Which side the soft map averages matters once P is soft (for a permutation both are the
// paper's Eq. 10). We follow the authors' code, ‖Φ_y − P Φ_x Cᵀ‖ (their Φ_x − p Φ_y Cᵀ with
// their C = our C_xy read from y to x): the fixed side is the plain embedding, so C → 0 costs
// L ≈ ‖Φ_y‖²/n ≈ k. The literal order, Φ_x Cᵀ − P Φ_y, is degenerate: at C = 0 every row of
// D is the same, P is uniform and L = ‖mean_j Φ_y(j)‖² ≈ 1 (only the constant eigenfunction,
// 1 on a unit-area shape, survives the average), below the 1.46 the ground-truth map scored
// in that form with 500 samples per shape on tr_reg_080 → 081 (bench fmap, before the switch).
// ε is relative to the mean squared distance, as the authors' code normalises the distance
// matrix by its mean (their kernel exp(−d / (2σ²)) with σ = 0.1, i.e. ε = 0.02, and T = 10
// row/column normalisations); the mean is differentiated too (it depends on C). Uniform
// marginals, as theirs. L is the mean over points of the squared residual, so it is k times
// the authors' MSE (which also averages over the k coordinates).
//
// The gradient reaches C through U directly and through P (the unrolled Sinkhorn backward of
// sinkhorn.h: exact for the T iterations computed, so it matches central differences for any
// T, at about the forward's cost):
//   R = V − P U,  R̄ = (2/n_y) R,  P̄ = −R̄ Uᵀ,  Z̄ = sinkhorn_backward(P̄),
//   D̄ = −Z̄/ε_D − (Σ Z̄ ∘ Z)/Σ D  (the second term from ε_D's dependence on D),
//   Ū = −Pᵀ R̄ + 2 (colsum(D̄) ∘ U − D̄ᵀ V),  C̄ = Ūᵀ Φ_x[S_x, :kx].
// On an exact map of a vertex-permuted copy with all vertices in both samples and small ε,
// P is the permutation and L vanishes; with independent random samples every point's partner
// is usually not in the other sample and L has a floor of about the squared embedding
// distance between neighbouring samples (like any sampled loss).
// Cost: two GEMMs (n_x n_y k), 2T + 1 exp passes over n_y × n_x forward, as many backward;
// memory 3·n_x·n_y doubles (Z and P kept for backward, one scratch matrix in backward).
// Computed in double whatever `real` is.
// Errors (sticky, g->err, NULL returned): NULL inputs, C larger than the bases, a sample
// out of range or empty, ε ≤ 0, iters < 0, all embeddings equal (mean(D) = 0), a
// non-finite C or loss.
#ifndef DFM_FMAP_SINKHORN_LOSS_H
#define DFM_FMAP_SINKHORN_LOSS_H

#include "autograd/graph.h"
#include "autograd/tensor.h"
#include "core/rng.h"
#include "fmap/pointmap.h"  // FmapBasis

// One side: the shape's basis and its vertex sample.
typedef struct SinkhornShape {
    FmapBasis basis;      // fmap/pointmap.h: evecs (nv, ld) row-major, M-orthonormal, the first k
                          // columns used (mass and evals unused)
    const int *samples;   // (n) vertex ids in [0, basis.nv) (repeats allowed)
    int n;
} SinkhornShape;

// Inputs:  c (ky, kx) C_xy; x, y as above with kx ≤ x->ld, ky ≤ y->ld (not copied: must
//          outlive backward); eps > 0 relative temperature (the authors' 0.02); iters ≥ 0
//          Sinkhorn iterations (the authors' 10).
// Outputs: (1, 1) L.
Tensor *fmap_loss_sinkhorn(Graph *g, Tensor *c, const SinkhornShape *x, const SinkhornShape *y, double eps, int iters);

extern const OpDesc OP_FMAP_LOSS_SINKHORN;  // its tape entries (op.h)

// n vertex ids drawn independently (with replacement) with probability proportional to each
// vertex's mass: the samples' empirical measure then estimates the surface's area measure
// whatever the triangulation, so the loss's uniform marginals on them compare two surfaces,
// not two vertex densities. Drawn uniformly over vertices instead (the authors' way), a mesh
// nine times denser on its left side puts 90% of its samples there, and entropic OT with
// uniform marginals must then push that 90% onto a partner whose left side holds 10% of its
// samples: the loss prefers a distorted map on such pairs.
// Inputs:  mass (nv) lumped vertex areas, finite, >= 0, with a positive sum; n >= 1; cdf (nv)
//          caller-allocated scratch.
// Outputs: idx (n) ids in [0, nv). Returns n, or -1 when the masses are not as required.
int fmap_sample_by_mass(int *idx, double *cdf, const double *mass, int nv, int n, Rng *rng);

#endif
