// Exact nearest neighbours through a tree of local principal frames, for large meshes
// (10⁴–10⁶ vertices), where the brute force of pointmap.h (fmap_nn_search) is quadratic: 35 s
// CPU for the first point map of a 164k-vertex pair with a model's C.
//
// The tree. The reference rows are split recursively into halves (±1) at the median of their
// first principal coordinate, ties by index, down to leaves of at most FMAP_NN_TREE_LEAF rows.
// Every node (leaves included) has its own frame: a centre (the mean of ≤ 256 evenly spaced
// rows) and the p = min(dim, 7) leading principal directions U of their covariance (subspace
// iteration from the parent's frame; any orthonormal frame is correct, a good one makes the
// bounds tight), the box of its rows' frame coordinates Uᵀ(r − centre) and the largest norm
// `resid` of their parts outside the frame. Everything is deterministic (sequential double
// arithmetic, no BLAS).
//
// A query q, g = q − centre: every row of a node is at least as far as the gap of Uᵀg to the
// box (in the frame) and ‖g⊥‖ − resid (outside it), squared and summed (the bound of
// fmap_nn_tree_node_bound2; Uᵀq and q·centre in float with their rounding bound). This is
// what prunes the first map of a model's C, whose references are thin in most of the dim
// directions while the queries lie far outside them: one frame for the whole cloud (the k-d
// tree this replaced, boxes in 32 global directions) opened 2,500 nodes per query at 41k
// vertices there, the local frames 630. A node whose bound exceeds the best distance found so
// far (plus a slack) is skipped, the nearer child first (depth first). A leaf's rows get float
// scores s̃ = ‖r‖² − 2 q·r in one vectorised pass (8 rows per vector), and only those within
// the rigorous rounding bound of fmap_nn_search of the best get their exact double distance
// (fmap/nn_dist.h, the definition every search of fmap ranks by); the nearest wins, ties to the
// smallest reference index. The slacks are far above any rounding, so no row that could win or
// tie is skipped: the result is exactly fmap_nn_search's, for any thread count and OpenBLAS
// kernel.
//
// First bounds: the given guesses, or a greedy descent per query (always into the child with the
// smaller bound) plus the leaf of the previous query's answer. Queries then run in the tree order
// of their first bound, 32 at a time through one traversal (each query pruned by its own
// bounds and best distance; a node's frame, dim × 8 floats, is read once for all of them:
// searched one by one, the frames of a large tree do not stay in cache, 1.6× slower at 41k),
// the blocks shared by the OpenMP threads; no result depends on that order.
//
// Cost (bench/run first_map on the generated creature pairs, process CPU, 1 thread, the
// brute force in brackets): at 41k vertices 0.69 s (1.66) for the axiomatic first map at dim
// 35, 0.99 (2.28) at dim 50, 3.29 (5.23) at dim 128, 1.77 (2.23) for the C of faust_r_wtfm
// (dim 50); at 164k 6.2 (36.6) at dim 50 and 6.5 (35.2) for the model's C: 530 nodes per
// query at 164k against 630 at 41k. Worst case (uniform noise in high dimension) the work is
// the brute force's, still exact (and fmap_nn_search_auto then runs the brute force).
// Memory: per leaf (32–64 rows) (dim + 1) × 64 floats (the leaf score rows), per node (about
// V/20 of them) dim × 8 floats and 27 doubles, per row 4 ints: 53 + 15 + 3 MB at dim 50 and
// 164k rows, 280 MB at 1M; the rows themselves are borrowed.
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
// How much the tree saves depends on the data, not only on (V, dim): per query its work is
// about FMAP_NN_TREE_COST rows of the brute force's float GEMM per node it opens (measured
// 52–77 on the cases of the cost paragraph above, bench/run first_map, 1 thread), the brute
// force's nr rows, so the tree pays when FMAP_NN_TREE_COST · nodes per query < nr. The nodes
// per query are measured on a sample of the queries (fmap_nn_tree_probe) before the search;
// the choice changes only the time, never the result (both are fmap_nn_search's map, bit for
// bit). Uniform noise in 128 dimensions at 20k rows opens about every node: the brute force.
enum {
    FMAP_NN_TREE_COST = 60,     // work per opened node (its bound, its share of leaf scans), in brute-force rows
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
