// Warm-search clusters (pointmap.h, FmapNNClusters) for large meshes, in O(V·dim·log V).
//
// fmap_nn_clusters_build places m farthest-point seeds over all V rows, O(V·m·dim): with
// m = V/20 that is quadratic (about 28 s per mesh at 164k vertices). Here the rows are first cut
// into compact chunks of FMAP_NN_CHUNK/2 .. FMAP_NN_CHUNK rows by recursive bisection (split at
// the median of the projections on the direction between two far-apart rows of the cell: a, the
// row farthest from the centroid, and b, the row farthest from a), then each chunk gets its own
// farthest-point seeds and Voronoi cells (fmap_nn_clusters_build, chunk_size/per_cluster seeds).
// Cost O(V·dim·(log V + FMAP_NN_CHUNK/per_cluster)): linear in V.
//
// Only the work of the warm search depends on the clusters, never its result. Measured on a
// FAUST_r ZoomOut step (5k vertices, 40-60 eigenvectors): 33-56 exact distances per query against
// 32-55 with the global seeds; bisection alone (cells of ≤ 32) gave 650-1000: the farthest-point
// cells are rounder. With V ≤ FMAP_NN_CHUNK there is one chunk and the clusters are exactly
// fmap_nn_clusters_build's.
#ifndef DFM_FMAP_NN_CELLS_H
#define DFM_FMAP_NN_CELLS_H

#include "core/error.h"
#include "fmap/pointmap.h"

enum { FMAP_NN_CHUNK = 2500 };

// Clusters of the rows of pts (n, dim), leading dimension ld ≥ dim, about per_cluster rows each
// (per_cluster ≥ 1; fmap_nn_clusters_build's m = n/per_cluster per chunk, at least 1).
// Outputs: cl allocated (free with fmap_nn_clusters_free); cluster c's rows are listed in
// increasing index. Returns 0, or -1 with err set (bad sizes, non-finite rows, memory; cl zeroed).
int fmap_nn_clusters_build_chunked(FmapNNClusters *cl, const double *pts, int n, int ld, int dim, int per_cluster,
                                   DfmError *err);

#endif
