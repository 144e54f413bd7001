// Exact nearest neighbours through a tree of local principal frames (see nn_tree.h).
#include "fmap/nn_tree.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifdef __FMA__
#include <immintrin.h>
#endif

#include "fmap/nn_dist.h"
#include "fmap/nn_search.h"
#include "fmap/nn_select.h"

enum {
    TREE_STACK = 64,     // DFS stack: depth + 1 entries, depth ≤ 26 (halving n < 2³¹ to leaves ≥ 16)
    TREE_BLOCK = 64,     // queries per scheduling block (phase 1)
    QBLOCK = 32,         // queries searched together in phase 2 (bits of a mask)
    NODE_SAMPLES = 256,  // rows (evenly spaced) that estimate a node's covariance
    NODE_ITERS = 4,      // subspace iterations per node, from the parent's frame
    ROOT_ITERS = 16,     // at the root, from the coordinate axes of largest variance
};

// Relative error bound on the frame coordinates and on ‖x‖² − ‖Uᵀx‖² (the squared norm
// outside the frame): orthonormality of U to ~1e-15 and sums of ≤ a few hundred terms, so
// 1e-12 is far above what rounding can do; it only loosens the bounds by a negligible amount.
#define FRAME_REL 1e-12

void fmap_nn_tree_free(FmapNNTree *t) {
    if (!t) return;
    free(t->order), free(t->pos), free(t->w), free(t->nodes);
    free(t->lo), free(t->hi), free(t->left), free(t->right), free(t->leaf), free(t->lf), free(t->pos_leaf);
    memset(t, 0, sizeof *t);
}

// Nodes of the subtree over s rows: a leaf when s ≤ LEAF, else a node and two halves
// ⌊s/2⌋, ⌈s/2⌉. Fixes the preorder numbering before anything is built.
static int subtree_nodes(int s) {
    if (s <= FMAP_NN_TREE_LEAF) return 1;
    return 1 + subtree_nodes(s / 2) + subtree_nodes(s - s / 2);
}

// ---- a node's frame: its rows' leading principal directions ----

// Orthonormalises the m columns of q (dim, m) row-major, by modified Gram-Schmidt, twice; a
// column that vanishes is replaced by the first unit vector e_i that survives.
static void orthonormalise(double *q, int dim, int m) {
    for (int c = 0; c < m; c++) {
        for (int pass = 0; pass < 2; pass++)
            for (int p = 0; p < c; p++) {
                double d = 0.0;
                for (int u = 0; u < dim; u++) d += q[(size_t)u * m + p] * q[(size_t)u * m + c];
                for (int u = 0; u < dim; u++) q[(size_t)u * m + c] -= d * q[(size_t)u * m + p];
            }
        double n2 = 0.0;
        for (int u = 0; u < dim; u++) n2 += q[(size_t)u * m + c] * q[(size_t)u * m + c];
        for (int e = 0; !(n2 > 1e-20) && e < dim; e++) {  // degenerate: try e_0, e_1, ...
            for (int u = 0; u < dim; u++) q[(size_t)u * m + c] = u == e;
            for (int pass = 0; pass < 2; pass++)
                for (int p = 0; p < c; p++) {
                    double d = q[(size_t)e * m + p];
                    if (pass) {
                        d = 0.0;
                        for (int u = 0; u < dim; u++) d += q[(size_t)u * m + p] * q[(size_t)u * m + c];
                    }
                    for (int u = 0; u < dim; u++) q[(size_t)u * m + c] -= d * q[(size_t)u * m + p];
                }
            n2 = 0.0;
            for (int u = 0; u < dim; u++) n2 += q[(size_t)u * m + c] * q[(size_t)u * m + c];
        }
        const double s = 1.0 / sqrt(n2);
        for (int u = 0; u < dim; u++) q[(size_t)u * m + c] *= s;
    }
}

// ---- the tree ----

typedef struct Builder {
    FmapNNTree *t;
    int p;           // frame directions per node, min(dim, FMAP_NN_TREE_FRAME)
    ProjKey *keys;   // (n) scratch
    double *cov;     // (dim, dim) scratch
    double *tmp;     // (dim, p) scratch
    double *x;       // (dim) scratch
    double *frames;  // (depth, dim, p) the frame of each node on the current path (warm starts)
} Builder;

// centre (dim) and U (dim, p) row-major for the rows at tree positions [lo, hi): the mean of
// ≤ NODE_SAMPLES evenly spaced rows and (approximately) the p leading principal directions of
// their covariance, by subspace iteration from `init` (the parent's frame) or, at the root,
// from the coordinate axes of largest variance. Any orthonormal U and any centre give exact
// results; a good frame makes the bounds tight.
static void node_frame(Builder *b, double *centre, double *U, const double *init, int lo, int hi) {
    const FmapNNTree *t = b->t;
    const int dim = t->dim, p = b->p, s = hi - lo;
    const int step = s > NODE_SAMPLES ? (s + NODE_SAMPLES - 1) / NODE_SAMPLES : 1;
    double *cov = b->cov, *x = b->x;
    memset(centre, 0, sizeof(double) * (size_t)dim);
    int ns = 0;
    for (int q = lo; q < hi; q += step, ns++) {
        const double *r = t->ref + (size_t)t->order[q] * t->ldr;
        for (int u = 0; u < dim; u++) centre[u] += r[u];
    }
    for (int u = 0; u < dim; u++) centre[u] /= ns;
    memset(cov, 0, sizeof(double) * (size_t)dim * dim);
    for (int q = lo; q < hi; q += step) {
        const double *r = t->ref + (size_t)t->order[q] * t->ldr;
        for (int u = 0; u < dim; u++) x[u] = r[u] - centre[u];
        for (int u = 0; u < dim; u++) {
            const double xu = x[u];
            double *cu = cov + (size_t)u * dim;
            for (int v = u; v < dim; v++) cu[v] += xu * x[v];
        }
    }
    for (int u = 0; u < dim; u++)
        for (int v = 0; v < u; v++) cov[(size_t)u * dim + v] = cov[(size_t)v * dim + u];
    int iters = NODE_ITERS;
    if (init) {
        memcpy(U, init, sizeof(double) * (size_t)dim * p);
    } else {
        iters = ROOT_ITERS;
        memset(U, 0, sizeof(double) * (size_t)dim * p);
        for (int c = 0; c < p; c++) {  // start: the p coordinate axes of largest variance
            int best = -1;
            for (int u = 0; u < dim; u++) {
                int taken = 0;
                for (int e = 0; e < c; e++) taken |= U[(size_t)u * p + e] != 0.0;
                if (!taken && (best < 0 || cov[(size_t)u * dim + u] > cov[(size_t)best * dim + best])) best = u;
            }
            U[(size_t)best * p + c] = 1.0;
        }
    }
    for (int it = 0; it < iters && p < dim; it++) {
        for (int u = 0; u < dim; u++)
            for (int c = 0; c < p; c++) {
                double a = 0.0;
                for (int v = 0; v < dim; v++) a += cov[(size_t)u * dim + v] * U[(size_t)v * p + c];
                b->tmp[(size_t)u * p + c] = a;
            }
        memcpy(U, b->tmp, sizeof(double) * (size_t)dim * p);
        orthonormalise(U, dim, p);
    }
    if (p == dim) orthonormalise(U, dim, p);
}

// Node `node` over tree positions [lo, hi) (t->order[lo, hi) holds its rows; reordered here
// for the children) at depth `depth`. Preorder numbering: the left child is node + 1.
static void build_node(Builder *b, int node, int lo, int hi, int depth) {
    FmapNNTree *t = b->t;
    const int dim = t->dim, p = b->p, s = hi - lo;
    double *U = b->frames + (size_t)depth * dim * p;
    float *W = t->w + (size_t)node * dim * FMAP_NN_TREE_W;
    FmapNNTreeNode *nd = t->nodes + node;
    double *centre = b->x + dim;  // (dim), after the row scratch
    node_frame(b, centre, U, depth ? U - (size_t)dim * p : NULL, lo, hi);
    // W = [U, 0, centre]; uc = Uᵀ centre.
    for (int u = 0; u < dim; u++) {
        for (int c = 0; c < FMAP_NN_TREE_W - 1; c++) W[(size_t)u * FMAP_NN_TREE_W + c] = c < p ? (float)U[(size_t)u * p + c] : 0.0f;
        W[(size_t)u * FMAP_NN_TREE_W + FMAP_NN_TREE_W - 1] = (float)centre[u];
    }
    for (int c = 0; c < FMAP_NN_TREE_W; c++) {
        double a = 0.0;
        if (c < p)
            for (int u = 0; u < dim; u++) a += U[(size_t)u * p + c] * centre[u];
        nd->uc[c] = a;
        // Lanes past the frame: no gap (the last lane holds q·centre in the bound, excluded).
        nd->lo[c] = c < p ? INFINITY : c == FMAP_NN_TREE_W - 1 ? -INFINITY : 0.0;
        nd->hi[c] = c < p ? -INFINITY : c == FMAP_NN_TREE_W - 1 ? INFINITY : 0.0;
    }
    nd->cn2 = row_norm2(centre, dim);
    nd->cn = sqrt(nd->cn2);
    // The box of the rows' frame coordinates Uᵀ(r − centre), and the largest norm outside the
    // frame, ‖x‖² − ‖Uᵀx‖² rounded up by FRAME_REL·‖x‖² (the bounds need an upper bound).
    double resid = 0.0;
    double *x = b->x;
    ProjKey *k = b->keys + lo;
    for (int q = lo; q < hi; q++) {
        const double *r = t->ref + (size_t)t->order[q] * t->ldr;
        for (int u = 0; u < dim; u++) x[u] = r[u] - centre[u];
        double in2 = 0.0;
        for (int c = 0; c < p; c++) {
            double a = 0.0;
            for (int u = 0; u < dim; u++) a += U[(size_t)u * p + c] * x[u];
            nd->lo[c] = a < nd->lo[c] ? a : nd->lo[c];
            nd->hi[c] = a > nd->hi[c] ? a : nd->hi[c];
            in2 += a * a;
            if (c == 0) k[q - lo].p = a;
        }
        k[q - lo].idx = t->order[q];
        const double x2 = row_norm2(x, dim), out2 = x2 - in2;
        const double rj = sqrt((out2 > 0.0 ? out2 : 0.0) + FRAME_REL * x2);
        resid = rj > resid ? rj : resid;
    }
    nd->resid = resid;
    t->lo[node] = lo, t->hi[node] = hi;
    if (s <= FMAP_NN_TREE_LEAF) {
        t->left[node] = t->right[node] = -1;
        t->leaf[node] = t->n_leaves++;
        for (int q = lo; q < hi; q++) t->pos_leaf[q] = node;
        return;
    }
    t->leaf[node] = -1;
    // Split at the median of the first principal coordinate (ties by index).
    const int half = s / 2;
    select_smallest(k, s, half);
    for (int q = lo; q < hi; q++) t->order[q] = k[q - lo].idx;
    const int l = node + 1, r = node + 1 + subtree_nodes(half);
    t->left[node] = l, t->right[node] = r;
    build_node(b, l, lo, lo + half, depth + 1);
    build_node(b, r, lo + half, hi, depth + 1);
}

int fmap_nn_tree_build(FmapNNTree *t, const double *ref, int nr, int ldr, int dim, DfmError *err) {
    memset(t, 0, sizeof *t);
    if (nr < 1 || dim < 1 || ldr < dim)
        return dfm_error_set(err, "fmap_nn_tree_build: bad sizes nr=%d dim=%d ldr=%d (need nr, dim >= 1, ldr >= dim)",
                             nr, dim, ldr);
    double rmax2 = 0.0;
    for (int j = 0; j < nr; j++) {
        const double n2 = row_norm2(ref + (size_t)j * ldr, dim);
        if (!isfinite(n2))
            return dfm_error_set(err, "fmap_nn_tree_build: reference row %d is not finite (NaN/Inf in the embedding)", j);
        rmax2 = n2 > rmax2 ? n2 : rmax2;
    }
    if (!(rmax2 < 1e30))
        return dfm_error_set(err, "fmap_nn_tree_build: reference rows too large for float scores (|r|^2 = %g)", rmax2);
    const int p = dim < FMAP_NN_TREE_FRAME ? dim : FMAP_NN_TREE_FRAME;
    const int nn = subtree_nodes(nr);
    t->ref = ref, t->ldr = ldr;
    t->n = nr, t->dim = dim, t->n_nodes = nn, t->rmax = sqrt(rmax2);
    t->order = malloc(sizeof(int) * (size_t)nr);
    t->pos = malloc(sizeof(int) * (size_t)nr);
    t->w = malloc(sizeof(float) * (size_t)nn * dim * FMAP_NN_TREE_W);
    t->nodes = malloc(sizeof(FmapNNTreeNode) * (size_t)nn);
    t->lo = malloc(sizeof(int) * (size_t)nn);
    t->hi = malloc(sizeof(int) * (size_t)nn);
    t->left = malloc(sizeof(int) * (size_t)nn);
    t->right = malloc(sizeof(int) * (size_t)nn);
    t->leaf = malloc(sizeof(int) * (size_t)nn);
    t->pos_leaf = malloc(sizeof(int) * (size_t)nr);
    Builder b = {t, p, malloc(sizeof(ProjKey) * (size_t)nr), malloc(sizeof(double) * (size_t)dim * dim),
                 malloc(sizeof(double) * (size_t)dim * p), malloc(sizeof(double) * (size_t)dim * 2),
                 malloc(sizeof(double) * (size_t)TREE_STACK * dim * p)};
    const int fail = !t->order || !t->pos || !t->w || !t->nodes || !t->lo || !t->hi || !t->left || !t->right ||
                     !t->leaf || !t->pos_leaf || !b.keys || !b.cov || !b.tmp || !b.x || !b.frames;
    if (!fail) {
        for (int j = 0; j < nr; j++) t->order[j] = j;
        build_node(&b, 0, 0, nr, 0);
        for (int q = 0; q < nr; q++) t->pos[t->order[q]] = q;
    }
    free(b.keys), free(b.cov), free(b.tmp), free(b.x), free(b.frames);
    if (fail) {
        fmap_nn_tree_free(t);
        return dfm_error_set(err, "fmap_nn_tree_build: out of memory (%d rows of %d)", nr, dim);
    }
    // Float score rows of each leaf, one coordinate after the other (8 rows per vector):
    // [−2r, ‖r‖²], padded with rows [0, FLT_MAX] that never qualify.
    const size_t per_leaf = (size_t)(dim + 1) * FMAP_NN_TREE_LEAF;
    t->lf = malloc(sizeof(float) * per_leaf * (size_t)t->n_leaves);
    if (!t->lf) {
        fmap_nn_tree_free(t);
        return dfm_error_set(err, "fmap_nn_tree_build: out of memory (%d rows of %d)", nr, dim);
    }
    for (int node = 0; node < nn; node++) {
        if (t->leaf[node] < 0) continue;
        float *L = t->lf + per_leaf * (size_t)t->leaf[node];
        for (int i = 0; i < FMAP_NN_TREE_LEAF; i++) {
            const int q = t->lo[node] + i;
            const int real = q < t->hi[node];
            // A padding row (q at or past hi, possibly past the last row) reads nothing.
            const double *r = real ? ref + (size_t)t->order[q] * ldr : NULL;
            for (int u = 0; u < dim; u++) L[(size_t)u * FMAP_NN_TREE_LEAF + i] = real ? (float)(-2.0 * r[u]) : 0.0f;
            L[(size_t)dim * FMAP_NN_TREE_LEAF + i] = real ? (float)row_norm2(r, dim) : FLT_MAX;
        }
    }
    return 0;
}

// A query: its rows in double and float, and the slacks of its bounds.
typedef struct Query {
    const double *q;  // (dim) original coordinates
    float *qf;        // (dim + 1) [q, 1] in float
    double tol;       // slack on every distance bound
    double qn2, qn;   // ‖q‖², ‖q‖
    double e1;        // rounding bound of a float frame coordinate (see node_bound2)
    double score_tol; // rounding bound of a float score plus slack (see leaf_scan)
} Query;

typedef float v8f __attribute__((vector_size(32)));

// acc + x·w in 8 float lanes: one fused multiply-add where the target has it (its rounding is
// within the bound of node_bound2 either way).
static inline v8f madd8(float x, v8f w, v8f acc) {
#ifdef __FMA__
    __m256 r = _mm256_fmadd_ps(_mm256_set1_ps(x), (__m256)w, (__m256)acc);
    return (v8f)r;
#else
    return acc + x * w;
#endif
}

// Lower bound on ‖q − r‖² over the node's rows (before the slack). With g = q − centre and the
// node's orthonormal frame U, ‖q − r‖² = ‖Uᵀg − Uᵀ(r − centre)‖² + ‖g⊥ − (r − centre)⊥‖²: the
// first term is at least the squared gap of Uᵀg to the box of the rows' frame coordinates, the
// second at least (‖g⊥‖ − resid)² where ‖g⊥‖ > resid, with ‖g⊥‖² = ‖q‖² − 2 q·centre +
// ‖centre‖² − ‖Uᵀg‖². Uᵀq and q·centre come from one float pass over W = [U, 0, centre]
// (8 lanes): a float dot of length dim (inputs rounded, any order, with or without fused
// multiply-adds) is within (dim + 3)·u·‖q‖‖w‖ of the exact one, u = 2⁻²⁴, ×1.5 for
// second-order terms: e1 = 1.5 (dim + 3) u ‖q‖ on each frame coordinate (‖U_k‖ = 1) and
// e1·‖centre‖ on q·centre. So the gaps are lowered by e1, ‖Uᵀg‖² is raised to Σ(|g_k| + e1)²,
// q·centre raised by e1·‖centre‖, and ‖g⊥‖² further lowered by FRAME_REL·(‖q‖ + ‖centre‖)²
// (the double rounding): every term stays below its exact value.
static inline double node_bound2(const FmapNNTree *t, const Query *qq, int node) {
    const int dim = t->dim;
    const float *W = t->w + (size_t)node * dim * FMAP_NN_TREE_W, *q = qq->qf;
    v8f acc[8];
    for (int k = 0; k < 8; k++) acc[k] = (v8f){0, 0, 0, 0, 0, 0, 0, 0};
    int u = 0;
    for (; u + 8 <= dim; u += 8)
        for (int k = 0; k < 8; k++) {
            v8f w;
            memcpy(&w, W + (size_t)(u + k) * FMAP_NN_TREE_W, sizeof w);
            acc[k] = madd8(q[u + k], w, acc[k]);
        }
    for (int k = 0; u < dim; u++, k++) {
        v8f w;
        memcpy(&w, W + (size_t)u * FMAP_NN_TREE_W, sizeof w);
        acc[k] = madd8(q[u], w, acc[k]);
    }
    const v8f y = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));  // Uᵀq, q·centre
    const FmapNNTreeNode *nd = t->nodes + node;
    const double e1 = qq->e1, qc = (double)y[7] + e1 * nd->cn;
    const nn_v4d g0 = (nn_v4d){y[0], y[1], y[2], y[3]} - nn_load4(nd->uc);
    const nn_v4d g1 = (nn_v4d){y[4], y[5], y[6], 0.0} - nn_load4(nd->uc + 4);
    const nn_v4d e = {e1, e1, e1, e1}, keep = {1.0, 1.0, 1.0, 0.0};
    // The gap of Uᵀg to [lo, hi]: lo − g or g − hi where positive (at most one is), minus e1.
    const nn_v4d l0 = nn_load4(nd->lo) - g0, h0 = g0 - nn_load4(nd->hi);
    const nn_v4d l1 = nn_load4(nd->lo + 4) - g1, h1 = g1 - nn_load4(nd->hi + 4);
    const nn_v4d x0 = (nn_v4d)((nn_v4l)l0 & (l0 > 0.0)) + (nn_v4d)((nn_v4l)h0 & (h0 > 0.0)) - e;
    const nn_v4d x1 = (nn_v4d)((nn_v4l)l1 & (l1 > 0.0)) + (nn_v4d)((nn_v4l)h1 & (h1 > 0.0)) - e;
    const nn_v4d p0 = (nn_v4d)((nn_v4l)x0 & (x0 > 0.0)), p1 = (nn_v4d)((nn_v4l)x1 & (x1 > 0.0));
    const nn_v4l abs_mask = {INT64_MAX, INT64_MAX, INT64_MAX, INT64_MAX};
    const nn_v4d m0 = (nn_v4d)((nn_v4l)g0 & abs_mask) + e, m1 = ((nn_v4d)((nn_v4l)g1 & abs_mask) + e) * keep;
    const nn_v4d gap2 = p0 * p0 + p1 * p1, in2v = m0 * m0 + m1 * m1;
    double s = (gap2[0] + gap2[1]) + (gap2[2] + gap2[3]);
    const double in2 = (in2v[0] + in2v[1]) + (in2v[2] + in2v[3]);
    const double sum = qq->qn + nd->cn;
    const double out2 = qq->qn2 - 2.0 * qc + nd->cn2 - in2 - FRAME_REL * sum * sum;
    if (out2 > 0.0) {
        const double o = sqrt(out2) - nd->resid;
        if (o > 0.0) s += o * o;
    }
    return s;
}

// Prunes when the bound exceeds ub: bound² > (ub + slack)², with the bound's own relative
// error (FRAME_REL on coordinates of size ≤ ‖q − mean‖ + ‖r − mean‖) inside the slack.
static inline int out_of_reach(double b2, double ub) { return b2 > ub * ub; }

// The rows of one leaf whose exact distance could be ≤ *best get it (the others cannot: their
// float score s̃ > ‖best‖ − ‖q‖² + score_tol means s > best − ‖q‖², i.e. ‖q − r‖² > best);
// updates *best, *bj (ties: smallest reference index).
static inline void leaf_scan(const FmapNNTree *t, const Query *qq, int node, double *best, int *bj,
                             long long *rows) {
    const int dim = t->dim, lo = t->lo[node], hi = t->hi[node];
    const float *L = t->lf + (size_t)(dim + 1) * FMAP_NN_TREE_LEAF * (size_t)t->leaf[node];
    enum { NV = FMAP_NN_TREE_LEAF / 8 };
    v8f acc[NV];
    for (int g = 0; g < NV; g++) acc[g] = (v8f){0, 0, 0, 0, 0, 0, 0, 0};
    for (int u = 0; u <= dim; u++) {
        const float qu = qq->qf[u];
        const v8f qv = {qu, qu, qu, qu, qu, qu, qu, qu};
        const float *row = L + (size_t)u * FMAP_NN_TREE_LEAF;
        for (int g = 0; g < NV; g++) {
            v8f x;
            memcpy(&x, row + 8 * g, sizeof x);
            acc[g] += qv * x;
        }
    }
    float sc[FMAP_NN_TREE_LEAF];
    memcpy(sc, acc, sizeof sc);
    double cut = *best - qq->qn2 + qq->score_tol;
    for (int i = 0; i < hi - lo; i++) {
        if ((double)sc[i] > cut) continue;
        const int p = lo + i;
        const int j = t->order[p];
        const double d = row_dist2_bounded(qq->q, t->ref + (size_t)j * t->ldr, dim, *best);
        (*rows)++;
        if (d < *best || (d == *best && j < *bj)) *best = d, *bj = j, cut = d - qq->qn2 + qq->score_tol;
    }
}

// The leaf a greedy descent reaches (always to the child with the smaller bound, left on ties),
// and the best row in it: *bj, *best.
static void greedy_guess(const FmapNNTree *t, const Query *qq, int *bj, double *best, long long *rows,
                         long long *nodes) {
    int node = 0;
    while (t->left[node] >= 0) {
        const int l = t->left[node], r = t->right[node];
        const double bl = node_bound2(t, qq, l), br = node_bound2(t, qq, r);
        *nodes += 2;
        node = br < bl ? r : l;
    }
    double b = INFINITY;
    int j = -1;
    leaf_scan(t, qq, node, &b, &j, rows);
    *bj = j, *best = b;
}

typedef struct StackEntry {
    double b2;  // squared lower bound of the node
    int node;
} StackEntry;

// The exact nearest row to q alone (the probe's search), starting from the bound of row *bj at
// squared distance *best: depth first, the child with the smaller bound first (measured faster
// than best first with a heap, which opened fewer nodes but lost more to the heap and the
// scattered accesses).
static void search_one(const FmapNNTree *t, const Query *qq, int *bj_io, double *best_io, long long *rows,
                       long long *nodes) {
    double best = *best_io;
    int bj = *bj_io;
    double ub = sqrt(best) + qq->tol;
    StackEntry st[TREE_STACK];  // a pop pushes at most 2: depth + 1 entries at most
    int sp = 0;
    st[sp++] = (StackEntry){node_bound2(t, qq, 0), 0};
    (*nodes)++;
    while (sp > 0) {
        const StackEntry e = st[--sp];
        if (out_of_reach(e.b2, ub)) continue;
        const int l = t->left[e.node];
        if (l < 0) {
            const double before = best;
            leaf_scan(t, qq, e.node, &best, &bj, rows);
            if (best != before) ub = sqrt(best) + qq->tol;
            continue;
        }
        const int r = t->right[e.node];
        const double bl = node_bound2(t, qq, l), br = node_bound2(t, qq, r);
        *nodes += 2;
        const int near = br < bl ? r : l, far = br < bl ? l : r;
        const double bn = br < bl ? br : bl, bf = br < bl ? bl : br;
        if (!out_of_reach(bf, ub)) st[sp++] = (StackEntry){bf, far};
        if (!out_of_reach(bn, ub)) st[sp++] = (StackEntry){bn, near};
    }
    *best_io = best, *bj_io = bj;
}

// A stack entry of search_block: a node and, per query of the block still to search it, its
// squared lower bound.
typedef struct BlockEntry {
    int node;
    uint32_t mask;  // bit k: query k of the block has the node within reach
    double b2[QBLOCK];
} BlockEntry;

// The exact nearest rows to the nb ≤ QBLOCK queries qq, from the bounds of rows bj at squared
// distances best: one depth-first traversal for all of them, each query kept in a node only
// while the node's bound for it is within its own reach (its own best distance so far plus its
// slack); only the order of the children is shared: the one with the smaller mean bound first. A node's frame is read once for the whole block, which is what makes this
// faster than nb separate searches (the frames of a large tree do not stay in cache).
static void search_block(const FmapNNTree *t, const Query *qq, int nb, int *bj, double *best, BlockEntry *st,
                         long long *rows, long long *nodes) {
    double ub[QBLOCK];
    for (int k = 0; k < nb; k++) ub[k] = sqrt(best[k]) + qq[k].tol;
    int sp = 0;
    st[0].node = 0;
    st[0].mask = nb == 32 ? UINT32_MAX : (UINT32_C(1) << nb) - 1;
    for (int k = 0; k < nb; k++) st[0].b2[k] = node_bound2(t, &qq[k], 0);
    *nodes += nb;
    sp = 1;
    while (sp > 0) {
        const BlockEntry *e = &st[--sp];
        const int node = e->node;
        uint32_t m = 0;
        for (uint32_t mm = e->mask; mm; mm &= mm - 1) {
            const int k = __builtin_ctz(mm);
            if (!out_of_reach(e->b2[k], ub[k])) m |= UINT32_C(1) << k;
        }
        if (!m) continue;
        const int l = t->left[node];
        if (l < 0) {
            for (; m; m &= m - 1) {
                const int k = __builtin_ctz(m);
                const double before = best[k];
                leaf_scan(t, &qq[k], node, &best[k], &bj[k], rows);
                if (best[k] != before) ub[k] = sqrt(best[k]) + qq[k].tol;
            }
            continue;
        }
        const int r = t->right[node];
        // e's slot is reused from here on: the children go to st[sp] and st[sp + 1].
        BlockEntry *el = &st[sp], *er = &st[sp + 1];
        uint32_t ml = 0, mr = 0;
        double sl = 0.0, sr = 0.0;
        for (; m; m &= m - 1) {
            const int k = __builtin_ctz(m);
            const double bl = node_bound2(t, &qq[k], l), br = node_bound2(t, &qq[k], r);
            *nodes += 2;
            if (!out_of_reach(bl, ub[k])) ml |= UINT32_C(1) << k, el->b2[k] = bl, sl += bl;
            if (!out_of_reach(br, ub[k])) mr |= UINT32_C(1) << k, er->b2[k] = br, sr += br;
        }
        el->node = l, el->mask = ml, er->node = r, er->mask = mr;
        // The nearer child is popped first: it goes on top.
        const int near_left = ml && (!mr || sl * __builtin_popcount(mr) <= sr * __builtin_popcount(ml));
        if (near_left) {
            BlockEntry tmp = *el;
            *el = *er, *er = tmp;
        }
        sp += 2;
    }
}

// Fills qq for query row q (qq->qf, dim + 1 floats, allocated by the caller).
static void query_prepare(Query *qq, const FmapNNTree *t, const double *q) {
    const int dim = t->dim;
    qq->q = q;
    // Slack: far above the rounding of the bounds (relative FRAME_REL on coordinates of size
    // ‖q − centre‖ + ‖r − centre‖ ≤ ‖q‖ + 3 max‖r‖) and of the square roots of the exact distances.
    qq->qn2 = row_norm2(q, dim);
    const double qn = sqrt(qq->qn2), scale = qn + 3.0 * t->rmax;
    qq->qn = qn;
    qq->e1 = 1.5 * (dim + 3.0) * ((double)FLT_EPSILON * 0.5) * qn;
    qq->tol = 1e-9 * scale;
    for (int u = 0; u < dim; u++) qq->qf[u] = (float)q[u];
    qq->qf[dim] = 1.0f;
    // A float score s̃ = Σ qf·[−2r, ‖r‖²] (a dot of length dim + 1, any order) against the exact
    // s = ‖r‖² − 2 q·r, u = 2⁻²⁴: inputs rounded to float 4u‖q‖‖r‖ + u‖r‖², the dot
    // (dim + 1)·u·(2‖q‖‖r‖ + ‖r‖²); ×1.5 for second-order terms (as fmap_nn_search). Plus a
    // slack far above the rounding of the double distances (relative ~dim·1e-16 of scale²).
    const double u = (double)FLT_EPSILON * 0.5, rm = t->rmax;
    qq->score_tol = 1.5 * u * ((2.0 * dim + 6.0) * qn * rm + (dim + 2.0) * rm * rm) + 1e-9 * scale * scale;
}

int fmap_nn_tree_search(int *nn, double *dist2, const FmapNNTree *t, const double *query, int nq, int ldq,
                        const int *guess, FmapNNTreeStats *stats, DfmError *err) {
    if (!t || t->n < 1) return dfm_error_set(err, "fmap_nn_tree_search: empty tree");
    const int dim = t->dim, n = t->n;
    if (nq < 1 || ldq < dim)
        return dfm_error_set(err, "fmap_nn_tree_search: bad sizes nq=%d ldq=%d (need nq >= 1, ldq >= dim = %d)", nq,
                             ldq, dim);
    if (guess)
        for (int i = 0; i < nq; i++)
            if (guess[i] < 0 || guess[i] >= n)
                return dfm_error_set(err, "fmap_nn_tree_search: guess %d is %d, outside [0, %d)", i, guess[i], n);
    for (int i = 0; i < nq; i++) {
        const double n2 = row_norm2(query + (size_t)i * ldq, dim);
        if (!isfinite(n2))
            return dfm_error_set(err, "fmap_nn_tree_search: query row %d is not finite (NaN/Inf in the embedding)", i);
        if (!(n2 < 1e30)) return dfm_error_set(err, "fmap_nn_tree_search: query row %d too large (|q|^2 = %g)", i, n2);
    }
    int *bj = malloc(sizeof(int) * (size_t)nq);          // (nq) best reference index so far
    double *best = malloc(sizeof(double) * (size_t)nq);  // (nq) its squared distance
    int *qord = malloc(sizeof(int) * (size_t)nq);        // (nq) queries in tree order of bj
    int *cnt = calloc((size_t)n + 1, sizeof(int));       // (n + 1) counting-sort offsets
    if (!bj || !best || !qord || !cnt) {
        free(bj), free(best), free(qord), free(cnt);
        return dfm_error_set(err, "fmap_nn_tree_search: out of memory (%d queries)", nq);
    }
    long long n_rows = 0, n_nodes = 0;
    int oom = 0;
    // Phase 1, the first bounds: the guesses, or a greedy descent per query.
#pragma omp parallel reduction(+ : n_rows, n_nodes)
    {
        float *qf = malloc(sizeof(float) * (size_t)(dim + 1));
        if (!qf) {
#pragma omp atomic write
            oom = 1;
        }
#pragma omp for schedule(dynamic, TREE_BLOCK)
        for (int i = 0; i < nq; i++) {
            if (!qf) continue;
            const double *q = query + (size_t)i * ldq;
            if (guess) {
                bj[i] = guess[i];
                best[i] = row_dist2(q, t->ref + (size_t)guess[i] * t->ldr, dim);
                n_rows++;
                continue;
            }
            Query qq = {.qf = qf};
            query_prepare(&qq, t, q);
            long long rows = 0, nodes = 0;
            greedy_guess(t, &qq, &bj[i], &best[i], &rows, &nodes);
            n_rows += rows, n_nodes += nodes;
        }
        free(qf);
    }
    if (!oom) {
        // Queries whose bounds come from nearby rows visit nearly the same nodes: run them
        // together (cache reuse). No result depends on the order.
        for (int i = 0; i < nq; i++) cnt[t->pos[bj[i]] + 1]++;
        for (int p = 0; p < n; p++) cnt[p + 1] += cnt[p];
        for (int i = 0; i < nq; i++) qord[cnt[t->pos[bj[i]]]++] = i;
        // Phase 2, the exact search, QBLOCK queries of that order at a time through one
        // traversal (search_block). Without guesses, each query first scans the leaf of the
        // previous query's first answer as well: neighbouring queries often share it, and a
        // tighter first bound opens fewer nodes.
        const int n_blocks = (nq + QBLOCK - 1) / QBLOCK;
#pragma omp parallel reduction(+ : n_rows, n_nodes)
        {
            float *qf = malloc(sizeof(float) * (size_t)(dim + 1) * QBLOCK);
            BlockEntry *stack = malloc(sizeof(BlockEntry) * TREE_STACK);
            if (!qf || !stack) {
#pragma omp atomic write
                oom = 1;
            }
#pragma omp for schedule(dynamic, 1)
            for (int blk = 0; blk < n_blocks; blk++) {
                if (!qf || !stack) continue;
                const int a0 = blk * QBLOCK, nb = nq - a0 < QBLOCK ? nq - a0 : QBLOCK;
                Query qq[QBLOCK];
                int bjb[QBLOCK];
                double bestb[QBLOCK];
                long long rows = 0, nodes = 0;
                for (int k = 0; k < nb; k++) {
                    const int i = qord[a0 + k];
                    qq[k].qf = qf + (size_t)k * (dim + 1);
                    query_prepare(&qq[k], t, query + (size_t)i * ldq);
                    bjb[k] = bj[i], bestb[k] = best[i];
                    if (!guess && k > 0)
                        leaf_scan(t, &qq[k], t->pos_leaf[t->pos[bj[qord[a0 + k - 1]]]], &bestb[k], &bjb[k], &rows);
                }
                search_block(t, qq, nb, bjb, bestb, stack, &rows, &nodes);
                for (int k = 0; k < nb; k++) {
                    const int i = qord[a0 + k];
                    bj[i] = bjb[k], best[i] = bestb[k];
                }
                n_rows += rows, n_nodes += nodes;
            }
            free(qf), free(stack);
        }
    }
    if (!oom)
        for (int i = 0; i < nq; i++) {
            nn[i] = bj[i];
            if (dist2) dist2[i] = best[i];
        }
    if (stats) stats->rows = n_rows, stats->nodes = n_nodes;
    free(bj), free(best), free(qord), free(cnt);
    if (oom) return dfm_error_set(err, "fmap_nn_tree_search: out of memory (query scratch)");
    return 0;
}

int fmap_nn_search_tree(int *nn, double *dist2, const double *query, int nq, int ldq, const double *ref, int nr,
                        int ldr, int dim, const int *guess, FmapNNTreeStats *stats, DfmError *err) {
    if (nq < 1 || nr < 1 || dim < 1 || ldq < dim || ldr < dim)
        return dfm_error_set(err,
                             "fmap_nn_search_tree: bad sizes nq=%d nr=%d dim=%d ldq=%d ldr=%d "
                             "(need nq, nr, dim >= 1 and ld >= dim)",
                             nq, nr, dim, ldq, ldr);
    FmapNNTree t;
    if (fmap_nn_tree_build(&t, ref, nr, ldr, dim, err)) return -1;
    int rc = fmap_nn_tree_search(nn, dist2, &t, query, nq, ldq, guess, stats, err);
    fmap_nn_tree_free(&t);
    return rc;
}



double fmap_nn_tree_probe(const FmapNNTree *t, const double *query, int nq, int ldq, int samples, DfmError *err) {
    if (!t || t->n < 1) return dfm_error_set(err, "fmap_nn_tree_probe: empty tree");
    if (nq < 1 || ldq < t->dim || samples < 1)
        return dfm_error_set(err, "fmap_nn_tree_probe: bad sizes nq=%d ldq=%d samples=%d (need nq, samples >= 1, ldq >= dim = %d)",
                             nq, ldq, samples, t->dim);
    if (samples > nq) samples = nq;
    const int dim = t->dim;
    float *qf = malloc(sizeof(float) * (size_t)(dim + 1));
    if (!qf) {
        free(qf);
        return dfm_error_set(err, "fmap_nn_tree_probe: out of memory (query scratch)");
    }
    long long rows = 0, nodes = 0;
    for (int s = 0; s < samples; s++) {
        const int i = (int)((long long)s * nq / samples);
        const double *q = query + (size_t)i * ldq;
        const double n2 = row_norm2(q, dim);
        if (!isfinite(n2) || !(n2 < 1e30)) {
            free(qf);
            return dfm_error_set(err, "fmap_nn_tree_probe: query row %d is not finite or too large (|q|^2 = %g)", i, n2);
        }
        Query qq = {.qf = qf};
        query_prepare(&qq, t, q);
        int bj;
        double best;
        greedy_guess(t, &qq, &bj, &best, &rows, &nodes);
        search_one(t, &qq, &bj, &best, &rows, &nodes);
    }
    free(qf);
    return (double)nodes / samples;
}

int fmap_nn_tree_pays(int nr, double nodes_per_query) { return FMAP_NN_TREE_COST * nodes_per_query < (double)nr; }

int fmap_nn_search_auto(int *nn, double *dist2, const double *query, int nq, int ldq, const double *ref, int nr,
                        int ldr, int dim, FmapNNAutoInfo *info, DfmError *err) {
    if (info) *info = (FmapNNAutoInfo){0, 0.0};
    if (nr < FMAP_NN_TREE_MIN_REFS) return fmap_nn_search(nn, dist2, query, nq, ldq, ref, nr, ldr, dim, err);
    if (nq < 1 || dim < 1 || ldq < dim || ldr < dim)
        return dfm_error_set(err,
                             "fmap_nn_search_auto: bad sizes nq=%d nr=%d dim=%d ldq=%d ldr=%d "
                             "(need nq, nr, dim >= 1 and ld >= dim)",
                             nq, nr, dim, ldq, ldr);
    FmapNNTree t;
    if (fmap_nn_tree_build(&t, ref, nr, ldr, dim, err)) return -1;
    const double nodes = fmap_nn_tree_probe(&t, query, nq, ldq, FMAP_NN_TREE_PROBE, err);
    if (nodes < 0) {
        fmap_nn_tree_free(&t);
        return -1;
    }
    const int tree = fmap_nn_tree_pays(nr, nodes);
    if (info) *info = (FmapNNAutoInfo){tree, nodes};
    int rc;
    if (tree) {
        rc = fmap_nn_tree_search(nn, dist2, &t, query, nq, ldq, NULL, NULL, err);
        fmap_nn_tree_free(&t);
    } else {
        fmap_nn_tree_free(&t);
        rc = fmap_nn_search(nn, dist2, query, nq, ldq, ref, nr, ldr, dim, err);
    }
    return rc;
}

double fmap_nn_tree_node_bound2(const FmapNNTree *t, const double *q, int node) {
    if (!t || node < 0 || node >= t->n_nodes) return NAN;
    float *qf = malloc(sizeof(float) * (size_t)(t->dim + 1));
    if (!qf) return NAN;
    Query qq = {.qf = qf};
    query_prepare(&qq, t, q);
    const double b = node_bound2(t, &qq, node);
    free(qf);
    return b;
}
