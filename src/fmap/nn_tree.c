// Exact nearest neighbours through a k-d tree in the principal frame of the references
// (see nn_tree.h).
#include "fmap/nn_tree.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmap/nn_dist.h"
#include "fmap/nn_search.h"
#include "fmap/nn_select.h"

enum {
    TREE_STACK = 64,       // DFS stack: depth + 1 entries, depth ≤ 26 (halving n < 2³¹ to leaves ≥ 16)
    TREE_BLOCK = 64,       // queries per scheduling block
    FRAME_SAMPLES = 4096,  // rows (evenly spaced) that estimate the covariance
    FRAME_ITERS = 24,      // subspace iterations for the principal directions
};

// Relative error bound on the rotated coordinates and on ‖x‖² − ‖Rᵀx‖² (the squared norm
// outside the frame): orthonormality of R to ~1e-14 and sums of ≤ 300 terms, so 1e-12 is
// far above what rounding can do; it only loosens the bounds by a negligible amount.
#define FRAME_REL 1e-12

void fmap_nn_tree_free(FmapNNTree *t) {
    if (!t) return;
    free(t->order), free(t->pos), free(t->frame), free(t->mean);
    free(t->lo), free(t->hi), free(t->left), free(t->right), free(t->box), free(t->eps), free(t->leaf), free(t->lf), free(t->pos_leaf);
    memset(t, 0, sizeof *t);
}

// Nodes of the subtree over s rows: a leaf when s ≤ LEAF, else a node and two halves
// ⌊s/2⌋, ⌈s/2⌉. Fixes the preorder numbering before anything is built.
static int subtree_nodes(int s) {
    if (s <= FMAP_NN_TREE_LEAF) return 1;
    return 1 + subtree_nodes(s / 2) + subtree_nodes(s - s / 2);
}

// ---- the frame: the m leading principal directions of the rows ----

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

// mean (dim) and frame (dim, m) row-major: the mean of the rows and an orthonormal basis of
// (approximately) their m leading principal directions, by subspace iteration on the
// covariance of evenly spaced sample rows. Any orthonormal frame gives exact results; a good
// one makes the boxes tight.
static int principal_frame(double *mean, double *frame, const double *ref, int n, int ldr, int dim, int m) {
    const int step = n > FRAME_SAMPLES ? (n + FRAME_SAMPLES - 1) / FRAME_SAMPLES : 1;
    double *cov = calloc((size_t)dim * dim, sizeof(double));  // (dim, dim)
    double *tmp = malloc(sizeof(double) * (size_t)dim * m);    // (dim, m)
    double *x = malloc(sizeof(double) * (size_t)dim);
    if (!cov || !tmp || !x) {
        free(cov), free(tmp), free(x);
        return -1;
    }
    memset(mean, 0, sizeof(double) * (size_t)dim);
    int ns = 0;
    for (int j = 0; j < n; j += step, ns++)
        for (int u = 0; u < dim; u++) mean[u] += ref[(size_t)j * ldr + u];
    for (int u = 0; u < dim; u++) mean[u] /= ns;
    for (int j = 0; j < n; j += step) {
        for (int u = 0; u < dim; u++) x[u] = ref[(size_t)j * ldr + u] - mean[u];
        for (int u = 0; u < dim; u++)
            for (int v = u; v < dim; v++) cov[(size_t)u * dim + v] += x[u] * x[v];
    }
    for (int u = 0; u < dim; u++)
        for (int v = 0; v < u; v++) cov[(size_t)u * dim + v] = cov[(size_t)v * dim + u];
    // Start: the m coordinate axes of largest variance.
    memset(frame, 0, sizeof(double) * (size_t)dim * m);
    char *taken = calloc((size_t)dim, 1);
    if (!taken) {
        free(cov), free(tmp), free(x);
        return -1;
    }
    for (int c = 0; c < m; c++) {
        int best = -1;
        for (int u = 0; u < dim; u++)
            if (!taken[u] && (best < 0 || cov[(size_t)u * dim + u] > cov[(size_t)best * dim + best])) best = u;
        taken[best] = 1;
        frame[(size_t)best * m + c] = 1.0;
    }
    free(taken);
    for (int it = 0; it < FRAME_ITERS && m < dim; it++) {
        for (int u = 0; u < dim; u++)
            for (int c = 0; c < m; c++) {
                double s = 0.0;
                for (int v = 0; v < dim; v++) s += cov[(size_t)u * dim + v] * frame[(size_t)v * m + c];
                tmp[(size_t)u * m + c] = s;
            }
        memcpy(frame, tmp, sizeof(double) * (size_t)dim * m);
        orthonormalise(frame, dim, m);
    }
    if (m == dim) orthonormalise(frame, dim, m);
    free(cov), free(tmp), free(x);
    return 0;
}

// y (m) = frameᵀ (x − mean); returns ‖x − mean‖².
static double rotate(double *y, const double *x, const double *mean, const double *frame, int dim, int m,
                     double *xc) {
    for (int u = 0; u < dim; u++) xc[u] = x[u] - mean[u];
    for (int c = 0; c < m; c++) y[c] = 0.0;
    for (int u = 0; u < dim; u++) {
        const double xu = xc[u];
        const double *f = frame + (size_t)u * m;
        for (int c = 0; c < m; c++) y[c] += xu * f[c];
    }
    return row_norm2(xc, dim);
}

// ---- the tree ----

typedef struct Builder {
    FmapNNTree *t;
    const double *y;      // (n, m) rotated rows, by reference index
    const double *resid;  // (n) bound on the norm outside the frame, by reference index
    ProjKey *keys;        // (n) scratch
} Builder;

// Node `node` over tree positions [lo, hi) (t->order[lo, hi) holds its rows; reordered here
// for the children). Preorder numbering: the left child is node + 1.
static void build_node(Builder *b, int node, int lo, int hi) {
    FmapNNTree *t = b->t;
    const int m = t->m, s = hi - lo;
    double *bl = t->box + (size_t)node * 2 * t->m4, *bh = bl + t->m4;
    for (int c = 0; c < m; c++) bl[c] = INFINITY, bh[c] = -INFINITY;
    for (int c = m; c < t->m4; c++) bl[c] = bh[c] = 0.0;  // padding: no gap
    double eps = 0.0;
    for (int p = lo; p < hi; p++) {
        const int j = t->order[p];
        const double *y = b->y + (size_t)j * m;
        for (int c = 0; c < m; c++) bl[c] = y[c] < bl[c] ? y[c] : bl[c], bh[c] = y[c] > bh[c] ? y[c] : bh[c];
        eps = b->resid[j] > eps ? b->resid[j] : eps;
    }
    t->eps[node] = eps;
    t->lo[node] = lo, t->hi[node] = hi;
    if (s <= FMAP_NN_TREE_LEAF) {
        t->left[node] = t->right[node] = -1;
        t->leaf[node] = t->n_leaves++;
        for (int p = lo; p < hi; p++) t->pos_leaf[p] = node;
        return;
    }
    t->leaf[node] = -1;
    int axis = 0;  // the widest side of the box (first on ties)
    for (int c = 1; c < m; c++)
        if (bh[c] - bl[c] > bh[axis] - bl[axis]) axis = c;
    ProjKey *k = b->keys + lo;
    for (int p = lo; p < hi; p++) {
        k[p - lo].p = b->y[(size_t)t->order[p] * m + axis];
        k[p - lo].idx = t->order[p];
    }
    const int half = s / 2;
    select_smallest(k, s, half);
    for (int p = lo; p < hi; p++) t->order[p] = k[p - lo].idx;
    const int l = node + 1, r = node + 1 + subtree_nodes(half);
    t->left[node] = l, t->right[node] = r;
    build_node(b, l, lo, lo + half);
    build_node(b, r, lo + half, hi);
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
    const int m = dim < FMAP_NN_TREE_FRAME ? dim : FMAP_NN_TREE_FRAME;
    const int nn = subtree_nodes(nr);
    t->ref = ref, t->ldr = ldr;
    t->n = nr, t->dim = dim, t->m = m, t->m4 = (m + 3) & ~3, t->n_nodes = nn, t->rmax = sqrt(rmax2);
    t->order = malloc(sizeof(int) * (size_t)nr);
    t->pos = malloc(sizeof(int) * (size_t)nr);
    t->frame = malloc(sizeof(double) * (size_t)dim * m);
    t->mean = malloc(sizeof(double) * (size_t)dim);
    t->lo = malloc(sizeof(int) * (size_t)nn);
    t->hi = malloc(sizeof(int) * (size_t)nn);
    t->left = malloc(sizeof(int) * (size_t)nn);
    t->right = malloc(sizeof(int) * (size_t)nn);
    t->box = malloc(sizeof(double) * (size_t)nn * 2 * t->m4);
    t->eps = malloc(sizeof(double) * (size_t)nn);
    t->leaf = malloc(sizeof(int) * (size_t)nn);
    t->pos_leaf = malloc(sizeof(int) * (size_t)nr);
    ProjKey *keys = malloc(sizeof(ProjKey) * (size_t)nr);
    double *y = malloc(sizeof(double) * (size_t)nr * m);   // (nr, m) rotated rows by reference index
    double *res = malloc(sizeof(double) * (size_t)nr);      // (nr) by reference index
    int fail = !t->order || !t->pos || !t->frame || !t->mean || !t->lo || !t->hi ||
               !t->left || !t->right || !t->box || !t->eps || !t->leaf || !t->pos_leaf || !keys || !y || !res;
    if (!fail) fail = principal_frame(t->mean, t->frame, ref, nr, ldr, dim, m);
    if (fail) {
        free(keys), free(y), free(res);
        fmap_nn_tree_free(t);
        return dfm_error_set(err, "fmap_nn_tree_build: out of memory (%d rows of %d)", nr, dim);
    }
    int oom = 0;
#pragma omp parallel
    {
        double *xc = malloc(sizeof(double) * (size_t)dim);
        if (!xc) {
#pragma omp atomic write
            oom = 1;
        }
#pragma omp for schedule(static)
        for (int j = 0; j < nr; j++) {
            if (!xc) continue;
            double *yj = y + (size_t)j * m;
            const double x2 = rotate(yj, ref + (size_t)j * ldr, t->mean, t->frame, dim, m, xc);
            // Norm outside the frame, ‖x‖² − ‖y‖², rounded up by FRAME_REL·‖x‖² (an upper
            // bound is what the node bounds need).
            const double out2 = x2 - row_norm2(yj, m);
            res[j] = m == dim ? sqrt(FRAME_REL * x2) : sqrt((out2 > 0 ? out2 : 0.0) + FRAME_REL * x2);
        }
        free(xc);
    }
    if (oom) {
        free(keys), free(y), free(res);
        fmap_nn_tree_free(t);
        return dfm_error_set(err, "fmap_nn_tree_build: out of memory (%d coordinates)", dim);
    }
    for (int j = 0; j < nr; j++) t->order[j] = j;
    Builder b = {t, y, res, keys};
    build_node(&b, 0, 0, nr);
    for (int p = 0; p < nr; p++) {
        const int j = t->order[p];
        t->pos[j] = p;
    }
    free(keys), free(y), free(res);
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
            const int p = t->lo[node] + i;
            const int real = p < t->hi[node];
            // A padding row (p at or past hi, possibly past the last row) reads nothing.
            const double *r = real ? ref + (size_t)t->order[p] * ldr : NULL;
            for (int u = 0; u < dim; u++) L[(size_t)u * FMAP_NN_TREE_LEAF + i] = real ? (float)(-2.0 * r[u]) : 0.0f;
            L[(size_t)dim * FMAP_NN_TREE_LEAF + i] = real ? (float)row_norm2(r, dim) : FLT_MAX;
        }
    }
    return 0;
}

// A query in the tree's frame: its rotated coordinates w (m) and a lower bound on its norm
// outside the frame.
typedef struct Query {
    const double *q;  // (dim) original coordinates
    double *w;        // (m)
    float *qf;        // (dim + 1) [q, 1] in float
    double out;       // ≤ ‖(q − mean) − frame w‖
    double tol;       // slack on every distance bound
    double qn2;       // ‖q‖²
    double score_tol; // rounding bound of a float score plus slack (see leaf_scan)
} Query;

// Lower bound on ‖q − r‖ over the node's rows (before the slack): the box in the frame, and
// outside it |‖q⊥‖ − ‖r⊥‖| ≥ out − eps.
static inline double node_bound2(const FmapNNTree *t, const Query *qq, int node) {
    const int m4 = t->m4;
    const double *bl = t->box + (size_t)node * 2 * m4, *bh = bl + m4;
    nn_v4d acc = {0, 0, 0, 0};
    for (int c = 0; c < m4; c += 4) {
        // The gap to [bl, bh]: a or b where positive (at most one is), exactly.
        const nn_v4d w = nn_load4(qq->w + c), a = nn_load4(bl + c) - w, b = w - nn_load4(bh + c);
        const nn_v4d d = (nn_v4d)((nn_v4l)a & (a > 0.0)) + (nn_v4d)((nn_v4l)b & (b > 0.0));
        acc += d * d;
    }
    double s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    const double o = qq->out - t->eps[node];
    if (o > 0) s += o * o;
    return s;
}

// Prunes when the bound exceeds ub: bound² > (ub + slack)², with the bound's own relative
// error (FRAME_REL on coordinates of size ≤ ‖q − mean‖ + ‖r − mean‖) inside the slack.
static inline int out_of_reach(double b2, double ub) { return b2 > ub * ub; }

typedef float v8f __attribute__((vector_size(32)));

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

// The exact nearest row to q, starting from the bound of row *bj at squared distance *best:
// depth first, the child with the smaller bound first (measured faster than best first with a
// heap, which opened fewer nodes but lost more to the heap and the scattered accesses).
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

// Fills qq for query row q (w of t->m entries allocated by the caller; xc (dim) scratch).
static void query_prepare(Query *qq, const FmapNNTree *t, const double *q, double *xc) {
    // (qq->w and qq->qf are set by the caller)
    const int dim = t->dim, m = t->m;
    qq->q = q;
    const double x2 = rotate(qq->w, q, t->mean, t->frame, dim, m, xc);
    for (int c = m; c < t->m4; c++) qq->w[c] = 0.0;
    const double out2 = x2 - row_norm2(qq->w, m) - FRAME_REL * x2;  // rounded down: a lower bound
    qq->out = m == dim || out2 <= 0 ? 0.0 : sqrt(out2);
    // Slack: far above the rounding of the bounds (relative FRAME_REL on coordinates of size
    // ‖q − mean‖ + ‖r − mean‖ ≤ ‖q‖ + 3 max‖r‖) and of the square roots of the exact distances.
    qq->qn2 = row_norm2(q, dim);
    const double qn = sqrt(qq->qn2), scale = qn + 3.0 * t->rmax;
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
        double *w = malloc(sizeof(double) * (size_t)(t->m4 + dim));
        float *qf = malloc(sizeof(float) * (size_t)(dim + 1));
        if (!w || !qf) {
#pragma omp atomic write
            oom = 1;
        }
#pragma omp for schedule(dynamic, TREE_BLOCK)
        for (int i = 0; i < nq; i++) {
            if (!w || !qf) continue;
            const double *q = query + (size_t)i * ldq;
            if (guess) {
                bj[i] = guess[i];
                best[i] = row_dist2(q, t->ref + (size_t)guess[i] * t->ldr, dim);
                n_rows++;
                continue;
            }
            Query qq = {.w = w, .qf = qf};
            query_prepare(&qq, t, q, w + t->m4);
            long long rows = 0, nodes = 0;
            greedy_guess(t, &qq, &bj[i], &best[i], &rows, &nodes);
            n_rows += rows, n_nodes += nodes;
        }
        free(w), free(qf);
    }
    if (!oom) {
        // Queries whose bounds come from nearby rows visit nearly the same nodes: run them
        // together (cache reuse). No result depends on the order.
        for (int i = 0; i < nq; i++) cnt[t->pos[bj[i]] + 1]++;
        for (int p = 0; p < n; p++) cnt[p + 1] += cnt[p];
        for (int i = 0; i < nq; i++) qord[cnt[t->pos[bj[i]]]++] = i;
        // Phase 2, the exact search. Without guesses, the leaf of the previous query's answer (in
        // this thread's run of the order) is scanned first: neighbouring queries often share it,
        // and a tighter first bound opens fewer nodes (measured: 669 -> 596 nodes per query on a
        // 41k-vertex first search; 510 with the answer itself as the guess).
#pragma omp parallel reduction(+ : n_rows, n_nodes)
        {
            double *w = malloc(sizeof(double) * (size_t)(t->m4 + dim));
            float *qf = malloc(sizeof(float) * (size_t)(dim + 1));
            if (!w || !qf) {
#pragma omp atomic write
                oom = 1;
            }
            int prev = -1;
#pragma omp for schedule(dynamic, TREE_BLOCK)
            for (int a = 0; a < nq; a++) {
                if (!w || !qf) continue;
                const int i = qord[a];
                Query qq = {.w = w, .qf = qf};
                query_prepare(&qq, t, query + (size_t)i * ldq, w + t->m4);
                long long rows = 0, nodes = 0;
                if (!guess && prev >= 0) leaf_scan(t, &qq, t->pos_leaf[t->pos[prev]], &best[i], &bj[i], &rows);
                search_one(t, &qq, &bj[i], &best[i], &rows, &nodes);
                n_rows += rows, n_nodes += nodes;
                prev = bj[i];
            }
            free(w), free(qf);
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
    double *w = malloc(sizeof(double) * (size_t)(t->m4 + dim));
    float *qf = malloc(sizeof(float) * (size_t)(dim + 1));
    if (!w || !qf) {
        free(w), free(qf);
        return dfm_error_set(err, "fmap_nn_tree_probe: out of memory (query scratch)");
    }
    long long rows = 0, nodes = 0;
    for (int s = 0; s < samples; s++) {
        const int i = (int)((long long)s * nq / samples);
        const double *q = query + (size_t)i * ldq;
        const double n2 = row_norm2(q, dim);
        if (!isfinite(n2) || !(n2 < 1e30)) {
            free(w), free(qf);
            return dfm_error_set(err, "fmap_nn_tree_probe: query row %d is not finite or too large (|q|^2 = %g)", i, n2);
        }
        Query qq = {.w = w, .qf = qf};
        query_prepare(&qq, t, q, w + t->m4);
        int bj;
        double best;
        greedy_guess(t, &qq, &bj, &best, &rows, &nodes);
        search_one(t, &qq, &bj, &best, &rows, &nodes);
    }
    free(w), free(qf);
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
