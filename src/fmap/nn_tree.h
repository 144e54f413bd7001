// Exact nearest neighbours through a k-d tree, for large meshes (10⁴–10⁶ vertices), where the
// brute force of pointmap.h (fmap_nn_search) is quadratic: 31 s CPU for the first point map of
// a 164k-vertex pair.
//
// The tree. The reference rows are rotated into the frame of their m = min(dim, 32) leading
// principal directions (subspace iteration on the covariance of ≤ 4096 evenly spaced rows; any
// orthonormal frame is correct, a good one makes the bounds tight) and split recursively into
// halves (±1) at the median of the widest side of the node's bounding box, ties by index, down
// to leaves of at most FMAP_NN_TREE_LEAF rows. Each node keeps its box in the frame and a bound
// on the norm its rows have outside the frame. Everything is deterministic (sequential double
// arithmetic, no BLAS).
//
// A query. A node's rows are all at least as far as the box in the frame plus, outside it,
// |‖q⊥‖ − ‖r⊥‖|; a node whose bound exceeds the best distance found so far (plus a slack) is
// skipped, the nearer child first (depth first). A leaf's rows get float scores
// s̃ = ‖r‖² − 2 q·r in one vectorised pass (8 rows per vector), and only those within the
// rigorous rounding bound of fmap_nn_search of the best get their exact double distance
// (fmap/nn_dist.h, the definition every search of fmap ranks by); the nearest wins, ties to the
// smallest reference index. The slacks are far above any rounding, so no row that could win or
// tie is skipped: the result is exactly fmap_nn_search's, for any thread count and OpenBLAS
// kernel.
//
// First bounds: the given guesses, or a greedy descent per query (always into the child with the
// smaller bound) plus the leaf of the previous query's answer. Queries then run in the tree order
// of their first bound (neighbours share the cache), in blocks shared by the OpenMP threads; no
// result depends on that order.
//
// Cost, measured on the first point map (k = 35) of generated creature pairs (bench/run
// large_mesh, process CPU time, 2 threads): ≈ 600 nodes opened per query at 41k vertices, 850 at
// 164k; the whole search grows like V^1.5 (fitted over 25k..199k) instead of V²: 11 s at 164k
// against 31 s for the brute force, 14.5 s at 199k. The first map's distances are extremely
// concentrated (the fitted C is small, so every reference is nearly as far as the nearest: 22%
// of them within 1% of it at 41k), which is what keeps the tree from pruning more; with good
// guesses (ZoomOut) far fewer nodes open. Worst case (uniform noise in high dimension) the work
// is the brute force's, still exact.
// Memory: per reference row dim + 1 floats (the leaf score rows), about m/6 doubles of boxes
// and 4 ints; the rows themselves are borrowed.
#ifndef DFM_FMAP_NN_TREE_H
#define DFM_FMAP_NN_TREE_H

#include "core/error.h"

enum {
    FMAP_NN_TREE_MIN_REFS = 20000,  // fmap_pointmap_from_C considers the tree from here on
                              // (below, the float GEMM brute force is as fast: 10k rows, equal)
    FMAP_NN_TREE_LEAF = 64,   // rows per leaf at most (a multiple of 8)
    FMAP_NN_TREE_FRAME = 7,   // principal directions of each node's frame (at most dim)
    FMAP_NN_TREE_W = 8,       // columns of a node's W: the frame (zero-padded to 7), the centre
};

// A node's bound data (the frame itself is in FmapNNTree.w).
typedef struct FmapNNTreeNode {
    double lo[FMAP_NN_TREE_W], hi[FMAP_NN_TREE_W];  // box of Uᵀ(r − centre) over the rows (padding: no gap)
    double uc[FMAP_NN_TREE_W];                      // Uᵀ centre (padding 0)
    double cn2, cn;                                 // ‖centre‖², ‖centre‖
    double resid;  // ≥ max over the rows of ‖(r − centre) − U Uᵀ(r − centre)‖
} FmapNNTreeNode;

typedef struct FmapNNTree {
    int n, dim;       // reference rows, coordinates
    int n_nodes;
    int *order;       // (n) reference index of the row at each tree position
    int *pos;         // (n) tree position of each reference index (inverse of order)
    const double *ref;  // (n, dim) the reference rows, leading dimension ldr (borrowed)
    int ldr;
    int *lo, *hi;     // (n_nodes) the node holds tree positions [lo, hi)
    int *left, *right;  // (n_nodes) children, -1 for a leaf (preorder: left = node + 1)
    float *w;         // (n_nodes, dim, FMAP_NN_TREE_W) per node [U, 0, centre] in float: U (dim, ≤ 7) orthonormal
    FmapNNTreeNode *nodes;  // (n_nodes)
    int *leaf;        // (n_nodes) slot of a leaf in lf, -1 for an inner node
    int *pos_leaf;    // (n) the leaf node holding each tree position
    int n_leaves;
    float *lf;        // (n_leaves, dim + 1, LEAF) per leaf the float rows [−2r, ‖r‖²], coordinate-major
    double rmax;      // max ‖r‖
} FmapNNTree;

// Builds the tree of ref (nr, dim) with leading dimension ldr ≥ dim. ref is borrowed: it must
// stay unchanged while the tree is used.
// Returns 0, or -1 with err set (bad sizes, non-finite rows, allocation failure; t zeroed).
int fmap_nn_tree_build(FmapNNTree *t, const double *ref, int nr, int ldr, int dim, DfmError *err);
void fmap_nn_tree_free(FmapNNTree *t);

// The squared lower bound a search prunes node `node` (0 ≤ node < t->n_nodes) with, for the
// query q (t->dim coordinates, finite): never above (min over the node's rows of ‖q − r‖ +
// 1e-9·(‖q‖ + 3 max‖r‖))², the slack the search adds (for tests). NAN for a bad node or no memory.
double fmap_nn_tree_node_bound2(const FmapNNTree *t, const double *q, int node);

// Work done by a search (for benchmarks and tests), summed over the queries.
typedef struct FmapNNTreeStats {
    long long rows;   // exact row distances computed
    long long nodes;  // node centroid distances computed
} FmapNNTreeStats;

// nn[i] = argmin_j ‖query_i − ref_j‖² over the tree's rows (ties: smallest j), exactly as
// fmap_nn_search.
// Inputs:  query (nq, dim) with leading dimension ldq ≥ t->dim; guess (nq) a reference index
//          per query or NULL (any values in [0, t->n) are correct; good ones are fast).
// Outputs: nn (nq) (may be the same array as guess); dist2 (nq) the squared distances, or
//          NULL; stats or NULL.
// Returns 0, or -1 with err set (bad sizes, guess out of range, non-finite query, memory).
int fmap_nn_tree_search(int *nn, double *dist2, const FmapNNTree *t, const double *query, int nq, int ldq,
                        const int *guess, FmapNNTreeStats *stats, DfmError *err);

// ---- choosing between the tree and the brute force (fmap_pointmap_from_C) ----
//
// How much the tree saves depends on the data, not only on (V, dim): on the generated 41k
// pairs (bench/run first_map, process CPU, 2 threads) the tree takes 0.71x the brute force's
// time for the axiomatic first map at dim 35 and 0.75x at dim 50, but 1.9x at dim 128 (96% of the
// references within 1% of the nearest distance) and 3.3x for the fitted C of a model
// (faust_r_wtfm, dim 50: 2,500 nodes per query); at 164k 0.29x (dim 35), 0.40x (dim 50), and
// 1.7x for the model's C. Per query the tree's work is about FMAP_NN_TREE_COST rows of the
// brute force's float GEMM per node it opens (measured 40–73 over those cases; 45 makes every
// one of their choices the faster), the brute force's nr rows, so the tree pays when
// FMAP_NN_TREE_COST · nodes per query < nr. The nodes per query are measured on a sample of
// the queries (fmap_nn_tree_probe) before the search; the choice changes only the time, never
// the result (both are fmap_nn_search's map, bit for bit).
enum {
    FMAP_NN_TREE_COST = 45,     // leaf-scan rows of work per opened node, in brute-force rows
    FMAP_NN_TREE_PROBE = 256,   // queries the probe searches
};

// Mean number of nodes (bounds computed) per query of a tree search, on `samples` evenly
// spaced queries (i = ⌊s·nq / samples⌋), searched one after the other in this thread from their
// greedy bound: the same number for any thread count and OpenBLAS kernel.
// Inputs: query (nq, dim) with leading dimension ldq ≥ t->dim; 1 ≤ samples (at most nq used).
// Returns the mean (≥ 1), or -1 with err set (bad sizes, non-finite query, memory).
double fmap_nn_tree_probe(const FmapNNTree *t, const double *query, int nq, int ldq, int samples, DfmError *err);

// The cost rule: 1 when a tree search of nodes_per_query nodes (fmap_nn_tree_probe) is
// expected to cost less than the brute force over nr references, else 0.
int fmap_nn_tree_pays(int nr, double nodes_per_query);

// What fmap_nn_search_auto did.
typedef struct FmapNNAutoInfo {
    int tree;            // 1: searched through the tree; 0: fmap_nn_search
    double probe_nodes;  // the probe's nodes per query (0 when no tree was built)
} FmapNNAutoInfo;

// The search of fmap_pointmap_from_C: fmap_nn_search below FMAP_NN_TREE_MIN_REFS references;
// else the tree is built and probed, and searched when fmap_nn_tree_pays, the brute force run
// otherwise. Arguments as fmap_nn_search; info or NULL. The result is fmap_nn_search's, bit
// for bit, whichever way is taken.
int fmap_nn_search_auto(int *nn, double *dist2, const double *query, int nq, int ldq, const double *ref, int nr,
                        int ldr, int dim, FmapNNAutoInfo *info, DfmError *err);

// Build, search, free: the drop-in for fmap_nn_search (same arguments, plus guess or NULL).
int fmap_nn_search_tree(int *nn, double *dist2, const double *query, int nq, int ldq, const double *ref, int nr,
                        int ldr, int dim, const int *guess, FmapNNTreeStats *stats, DfmError *err);

#endif
