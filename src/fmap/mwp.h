// MWP: point-map refinement by multiscale spectral manifold wavelet preservation (Hu, Li,
// Liu, Liu, "Efficient deformable shape correspondence via multiscale spectral manifold
// wavelets preservation", CVPR 2021), in the form the WTFM paper gives it (seed paper 004,
// Eq. 9 and its solution): given a point map Π, the functional map that carries the spectral
// manifold wavelets of every point at every scale to those of its image,
//     min_C Σ_s ‖C g_s(Λ_x) Φ_x⁺ − g_s(Λ_y) Φ_y⁺ Π‖,
// is, in our direction conventions (pointmap.h; C_xy of the point map p2p_yx),
//     C = (C_Π ∘ K_yx) ⊘ (1 d_xᵀ),   C_Π = Φ_y⁺ Π_yx Φ_x  (fmap_C_from_pointmap),
// with the Meyer kernels of wavelet.h (K_yx[i][j] = Σ_s g_s(λ^y_i) g_s(λ^x_j), d_x[j] =
// Σ_s g_s(λ^x_j)² = 1, each shape's bands relative to its own λ_k) — the WTFM layer's Eq. 8
// with indicator functions as features. The method alternates this with the point map of C
// (nearest neighbours, pointmap.h), like ZoomOut but at a fixed size k and with the band
// mask instead of growing the basis:
//     repeat iters times:  C = (C_{p2p} ∘ K_yx) ⊘ d_x;  p2p = pointmap(C)
// stopping early when the map no longer changes.
// What we could not check (the MWP paper was not available here): its initial map, its k
// and number of iterations. Ours: the initial map is the caller's (dfm match: the axiomatic
// functional map of axiomatic.h, k = 35, then its point map); k, nf and iters are
// parameters (defaults chosen on FAUST_r training pairs, README "MWP").
#ifndef DFM_FMAP_MWP_H
#define DFM_FMAP_MWP_H

#include "core/error.h"
#include "fmap/pointmap.h"

typedef struct MwpParams {
    int k;         // size of the maps (≤ the eigenpairs of both bases; both need evals)
    int n_scales;  // Meyer scales nf ≥ 1 (1 = no band mask: plain point-map / map iterations)
    int iters;     // at most this many map updates (≥ 1)
    const FmapNNClusters *clusters_x;  // clusters of x's vertices for the warm searches, or NULL
                                       // (then built here on Φ_x[:, :k], V_x / 20 of them)
} MwpParams;

// k = 100, nf = 5, 10 iterations.
MwpParams fmap_mwp_defaults(void);

// Inputs:  p2p_yx_init (V_y) initial point map y → x (values in [0, V_x)); bases x, y with
//          mass and evals (ld ≥ k).
// Outputs: p2p_yx (V_y) refined map (may be the same array as p2p_yx_init); c_xy (k, k) the
//          last filtered functional map, or NULL; *iters_done (or NULL): map updates run.
// Returns 0, or -1 with err set (bad parameters, an index out of range, memory).
int fmap_mwp_refine(double *c_xy, int *p2p_yx, const int *p2p_yx_init, const FmapBasis *x, const FmapBasis *y,
                    const MwpParams *params, int *iters_done, DfmError *err);

#endif
