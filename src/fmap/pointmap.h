// Point maps <-> functional maps (map directions: docs/conventions.md).
//
// Direction, once and for all:
//   C_xy (k_y, k_x) takes coefficients of a function on x to its coefficients on y:
//   C_xy A_x ≈ A_y.
//   The point map that goes with it, p2p_yx (V_y), sends each vertex v of y to the vertex
//   of x whose row of Φ_x C_xyᵀ is nearest (Euclidean) to row v of Φ_y. A function f on x
//   is carried to y by composition: (f ∘ p2p_yx)(v) = f(p2p_yx[v]).
//   Going back, C_xy = Φ_y⁺ Π_yx Φ_x, with Π_yx (V_y, V_x) the 0/1 matrix of p2p_yx.
//
// Nearest neighbours are exact (nn_search.h): the double-precision nearest neighbour, ties
// to the smallest reference index.
#ifndef DFM_FMAP_POINTMAP_H
#define DFM_FMAP_POINTMAP_H

#include "core/error.h"
#include "fmap/nn_search.h"

// A shape's spectral basis, as the functional-map code sees it (a view: nothing owned).
// From a geom Operators: {ops.nv, ops.k, ops.evecs, ops.mass, ops.evals}.
typedef struct FmapBasis {
    int nv;               // V
    int ld;               // K, the number of eigenvectors stored per row (k ≤ K is used)
    const double *evecs;  // (V, K) row-major, M-orthonormal: Φᵀ M Φ = I
    const double *mass;   // (V) lumped mass, or NULL (then maps are fitted by least squares)
    const double *evals;  // (K) ascending, or NULL (not needed by this file)
} FmapBasis;

// Point map y → x from a functional map x → y: fmap_nn_search_auto (nn_tree.h): fmap_nn_search,
// or for V_x ≥ FMAP_NN_TREE_MIN_REFS the tree search (local principal frames) when a probe of
// the queries says it costs less (the same result either way, bit for bit).
// Inputs:  c_xy (k_y, k_x) row-major; x, y bases with k_x ≤ x->ld, k_y ≤ y->ld.
// Outputs: p2p_yx (V_y), values in [0, V_x).
// Returns 0, or -1 with err set.
int fmap_pointmap_from_C(int *p2p_yx, const double *c_xy, int k_y, int k_x, const FmapBasis *x,
                         const FmapBasis *y, DfmError *err);

// Functional map x → y from a point map y → x: C_xy = Φ_y⁺ Φ_x[p2p_yx].
// With y->mass set, Φ_y⁺ = Φ_yᵀ M_y (the M-orthogonal projection; exact for a permutation);
// with y->mass NULL, the least-squares fit min ‖Φ_y C − Φ_x[p2p_yx]‖ (as pyFM / ZoomOut).
// Inputs:  p2p_yx (V_y) with values in [0, V_x); k_x ≤ x->ld, k_y ≤ y->ld.
// Outputs: c_xy (k_y, k_x) row-major, caller-allocated.
// Returns 0, or -1 with err set (index out of range, singular basis, allocation).
int fmap_C_from_pointmap(double *c_xy, const int *p2p_yx, int k_y, int k_x, const FmapBasis *x,
                         const FmapBasis *y, DfmError *err);

// fmap_pointmap_from_C with the warm search: cl clusters the V_x vertices of x, guess (V_y)
// the previous point map (p2p_yx may be the same array).
int fmap_pointmap_from_C_warm(int *p2p_yx, const double *c_xy, int k_y, int k_x, const FmapBasis *x,
                              const FmapBasis *y, const FmapNNClusters *cl, const int *guess,
                              FmapNNWarmStats *stats, DfmError *err);

#endif
