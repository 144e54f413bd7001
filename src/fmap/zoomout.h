// ZoomOut: spectral upsampling of a functional map (Melzi, Ren, Rodolà, Sharma, Wonka,
// Ovsjanikov, "ZoomOut: Spectral Upsampling for Efficient Shape Correspondence",
// SIGGRAPH Asia 2019).
//
// Starting from C_xy of size k_init, alternate
//   p2p_yx = nearest neighbours of Φ_y[:, :k] among rows of Φ_x[:, :k] C_xyᵀ   (pointmap.h)
//   C_xy   = Φ_y[:, :k']⁺ Φ_x[p2p_yx, :k'],  k' = min(k + step, k_final)
// until k = k_final, and return the final C_xy (k_final, k_final) with its point map.
// Every point map is the exact nearest neighbour; after the first, the search starts from the
// previous map (pointmap.h, fmap_nn_search_warm), which the map barely changes between steps.
// Direction conventions as in pointmap.h.
#ifndef DFM_FMAP_ZOOMOUT_H
#define DFM_FMAP_ZOOMOUT_H

#include "core/error.h"
#include "fmap/pointmap.h"

typedef struct ZoomOutParams {
    int k_init;   // size of the initial map (k_init ≥ 1)
    int k_final;  // size of the final map (k_init ≤ k_final ≤ min(x->ld, y->ld))
    int step;     // growth per iteration (≥ 1; the paper uses 1)
    int n_samples;  // 0: every iteration on all vertices. n > k_final: the intermediate
                    // iterations match only n vertices of y, drawn at random (fixed seed),
                    // against all vertices of x, and fit C by least squares on those rows
                    // (the sampling acceleration of the paper); then one full-resolution
                    // refit at k_final, and the final point map uses all vertices.
    int brute_force;  // 1: every point map by brute force (fmap_nn_search). 0 (default): each
                      // search after the first starts from the previous point map
                      // (fmap_nn_search_warm): the same maps, much less work.
    int n_clusters;   // clusters of x's vertices for the warm search (0: V_x / 20; built by
                      // fmap_nn_clusters_build_chunked, nn_cells.h)
    const FmapNNClusters *clusters_x;  // precomputed clusters of x's vertices (e.g. per mesh, on
                      // Φ_x[:, :K], K ≥ k_final), or NULL: built from Φ_x[:, :k_final] per run
} ZoomOutParams;

// Inputs:  c_xy_init (k_init, k_init) row-major; bases x, y (y->mass set: M-orthogonal
//          projection; NULL: least squares, see fmap_C_from_pointmap).
// Outputs: c_xy_out (k_final, k_final), or NULL; p2p_yx (V_y) the final point map, or NULL.
// Returns 0, or -1 with err set (bad parameters, allocation failure).
int fmap_zoomout(double *c_xy_out, int *p2p_yx, const double *c_xy_init, const FmapBasis *x,
                 const FmapBasis *y, const ZoomOutParams *params, DfmError *err);

// Same, when the caller already has the point map of c_xy_init: p2p_yx_init (V_y) must be
// fmap_pointmap_from_C(c_xy_init) at k_init (it replaces ZoomOut's first search).
int fmap_zoomout_continue(double *c_xy_out, int *p2p_yx, const double *c_xy_init, const int *p2p_yx_init,
                          const FmapBasis *x, const FmapBasis *y, const ZoomOutParams *params, DfmError *err);

// Same, starting from a point map p2p_yx_init (V_y) instead of a functional map (the
// first C_xy of size k_init is fitted from it).
int fmap_zoomout_from_pointmap(double *c_xy_out, int *p2p_yx, const int *p2p_yx_init,
                               const FmapBasis *x, const FmapBasis *y,
                               const ZoomOutParams *params, DfmError *err);

#endif
