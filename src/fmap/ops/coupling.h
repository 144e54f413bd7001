// Coupling of the functional map with a soft point map built from the same features, as an
// unsupervised loss: the idea of Cao, Roetzer and Bernard, "Unsupervised Learning of Robust
// Spectral Shape Matching" (ULRSSM, SIGGRAPH 2023), written here in the vertex domain.
//
// C maps functions on src to functions on tgt (C Φ_srcᵀM_src f ≈ Φ_tgtᵀM_tgt g). The soft
// point map tgt → src from the features is
//     Π_ij = softmax_j( ⟨f̂^tgt_i, f̂^src_j⟩ / τ ),   f̂ = f / ‖f‖ (each vertex's feature row),
// which transports a function f_src to Π f_src on tgt. Both should move the basis of src the
// same way, Φ_tgt C = Π Φ_src, so the loss is the mass-weighted residual
//     L = (V_tgt / n_tgt) Σ_{i ∈ S_tgt} m_i ‖(Φ_tgt C)_i − Σ_{j ∈ S_src} Π_ij (Φ_src)_j‖²,
// summed over a sample S_tgt of n_tgt tgt vertices, with the softmax taken over a sample S_src
// of src vertices. With every vertex in both samples and Φᵀ M Φ = I, L = ‖C − Φ_tgtᵀ M Π Φ_src‖²
// plus the part of Π Φ_src outside the span of the first k tgt eigenfunctions (which rewards
// smooth soft maps). The factor V/n makes a sampled L an estimate of the full one.
// Sampling keeps the (n_tgt, n_src) similarity small: 5k × 5k would cost 100 MB per direction.
//
// The gradient reaches C directly and both feature tensors through Π (softmax, then the row
// normalisation). Computed in `real` (float in training, double in the gradient checks), the
// sum of squares in double.
// Errors (sticky, g->err, NULL returned): NULL inputs, shape mismatches (C not (k, k) with
// k ≤ ld, feature widths differ, a sample index out of range), τ ≤ 0, a zero feature row in a
// sample, a non-finite loss.
#ifndef DFM_FMAP_OPS_COUPLING_H
#define DFM_FMAP_OPS_COUPLING_H

#include "autograd/graph.h"
#include "autograd/tensor.h"
#include "core/rng.h"
#include "fmap/pointmap.h"  // FmapBasis

// One side of the coupling: the shape's basis (fmap/pointmap.h: evecs (nv, ld) row-major, the
// first k columns used; mass (nv), used on tgt only; evals unused) and its vertex sample.
typedef struct CouplingShape {
    FmapBasis basis;
    const int *samples;   // (n) distinct vertex ids in [0, basis.nv)
    int n;
} CouplingShape;

// Inputs:  c (k, k) C_src→tgt; f_src (V_src, P), f_tgt (V_tgt, P) features (any of the three
//          may require gradients); src, tgt as above (not copied: must outlive backward);
//          tau > 0 the softmax temperature (ULRSSM uses 0.07 on normalised features).
// Outputs: (1, 1) L.
extern const OpDesc OP_FMAP_LOSS_COUPLING;  // its tape entries (op.h)
Tensor *fmap_loss_coupling(Graph *g, Tensor *c, Tensor *f_src, Tensor *f_tgt, const CouplingShape *src,
                           const CouplingShape *tgt, double tau);

// n distinct vertex ids drawn uniformly from [0, nv) (partial Fisher–Yates); n ≥ nv gives
// 0..nv−1 in order. Outputs: idx (min(n, nv)), caller-allocated with room for nv. Returns the
// count written.
int fmap_coupling_sample(int *idx, int nv, int n, Rng *rng);

#endif
