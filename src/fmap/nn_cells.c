// Warm-search clusters in linear time (see nn_cells.h).
#include "fmap/nn_cells.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmap/nn_dist.h"
#include "fmap/nn_select.h"

typedef struct Bisect {
    const double *pts;
    int ld, dim, max_size;
    int *order;     // (n) being partitioned
    ProjKey *keys;  // (n) scratch
    double *c;      // (dim) scratch
    int *start;     // (n + 1) chunk starts, appended in order
    int m;
} Bisect;

// Chunks of at most max_size rows: split [lo, hi) at the median of the projections on the
// direction between a (the row farthest from the centroid) and b (the row farthest from a),
// the principal axis of a compact cloud up to a constant, in all dim coordinates.
static void bisect(Bisect *b, int lo, int hi) {
    const int s = hi - lo, dim = b->dim;
    if (s <= b->max_size) {
        b->start[b->m++] = lo;
        return;
    }
    double *c = b->c;
    memset(c, 0, sizeof(double) * (size_t)dim);
    for (int p = lo; p < hi; p++) {
        const double *r = b->pts + (size_t)b->order[p] * b->ld;
        for (int u = 0; u < dim; u++) c[u] += r[u];
    }
    for (int u = 0; u < dim; u++) c[u] /= (double)s;
    double far = -1.0;
    int pa = lo;
    for (int p = lo; p < hi; p++) {
        const double d2 = row_dist2(b->pts + (size_t)b->order[p] * b->ld, c, dim);
        if (d2 > far) far = d2, pa = p;
    }
    const double *a = b->pts + (size_t)b->order[pa] * b->ld;
    far = -1.0;
    int pb = lo;
    for (int p = lo; p < hi; p++) {
        const double d2 = row_dist2(b->pts + (size_t)b->order[p] * b->ld, a, dim);
        if (d2 > far) far = d2, pb = p;
    }
    const double *e = b->pts + (size_t)b->order[pb] * b->ld;
    ProjKey *k = b->keys + lo;
    for (int p = lo; p < hi; p++) {
        const double *r = b->pts + (size_t)b->order[p] * b->ld;
        double dot = 0.0;
        for (int u = 0; u < dim; u++) dot += (r[u] - a[u]) * (e[u] - a[u]);
        k[p - lo].p = dot;  // all 0 when the rows coincide: then split by index
        k[p - lo].idx = b->order[p];
    }
    const int half = s / 2;
    select_smallest(k, s, half);
    for (int p = lo; p < hi; p++) b->order[p] = k[p - lo].idx;
    bisect(b, lo, lo + half);
    bisect(b, lo + half, hi);
}

static int cmp_int(const void *a, const void *b) {
    const int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

int fmap_nn_clusters_build_chunked(FmapNNClusters *cl, const double *pts, int n, int ld, int dim, int per_cluster,
                                   DfmError *err) {
    memset(cl, 0, sizeof *cl);
    if (n < 1 || dim < 1 || ld < dim || per_cluster < 1)
        return dfm_error_set(err, "fmap_nn_clusters_build_chunked: bad sizes n=%d dim=%d ld=%d per_cluster=%d", n, dim,
                             ld, per_cluster);
    for (int v = 0; v < n; v++)
        if (!isfinite(row_norm2(pts + (size_t)v * ld, dim)))
            return dfm_error_set(err, "fmap_nn_clusters_build_chunked: row %d is not finite", v);
    const int chunk = n < FMAP_NN_CHUNK ? n : FMAP_NN_CHUNK;
    Bisect b = {pts, ld, dim, chunk, malloc(sizeof(int) * (size_t)n), malloc(sizeof(ProjKey) * (size_t)n),
                malloc(sizeof(double) * (size_t)dim), malloc(sizeof(int) * ((size_t)n + 1)), 0};
    cl->order = malloc(sizeof(int) * (size_t)n);
    cl->label = malloc(sizeof(int) * (size_t)n);
    cl->start = malloc(sizeof(int) * ((size_t)n + 1));
    double *buf = malloc(sizeof(double) * (size_t)chunk * dim);  // (chunk, dim) one chunk's rows
    int rc = -1;
    if (!b.order || !b.keys || !b.c || !b.start || !cl->order || !cl->label || !cl->start || !buf) {
        dfm_error_set(err, "fmap_nn_clusters_build_chunked: out of memory (n=%d)", n);
        goto done;
    }
    for (int v = 0; v < n; v++) b.order[v] = v;
    bisect(&b, 0, n);
    b.start[b.m] = n;
    int m = 0, filled = 0;
    for (int c = 0; c < b.m; c++) {
        const int s0 = b.start[c], len = b.start[c + 1] - s0;
        int *idx = b.order + s0;
        // Increasing index inside the chunk, so that a single chunk is exactly the global build.
        qsort(idx, (size_t)len, sizeof(int), cmp_int);
        for (int a = 0; a < len; a++) memcpy(buf + (size_t)a * dim, pts + (size_t)idx[a] * ld, sizeof(double) * dim);
        int mc = len / per_cluster;
        mc = mc < 1 ? 1 : mc;
        FmapNNClusters sub;
        if (fmap_nn_clusters_build(&sub, buf, len, dim, dim, mc, err)) goto done;
        for (int k = 0; k < sub.m; k++) {
            cl->start[m + k] = filled;
            for (int t = sub.start[k]; t < sub.start[k + 1]; t++) {
                const int v = idx[sub.order[t]];  // sub.order increasing, idx increasing: so is v
                cl->order[filled++] = v;
                cl->label[v] = m + k;
            }
        }
        m += sub.m;
        fmap_nn_clusters_free(&sub);
    }
    cl->start[m] = n;
    cl->n = n, cl->m = m;
    rc = 0;
done:
    free(b.order), free(b.keys), free(b.c), free(b.start), free(buf);
    if (rc) fmap_nn_clusters_free(cl);
    return rc;
}
