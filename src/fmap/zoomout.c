// ZoomOut (Melzi et al., SIGGRAPH Asia 2019): see zoomout.h.
#include "fmap/zoomout.h"

#include <stdlib.h>
#include <string.h>

#include "core/rng.h"
#include "fmap/nn_cells.h"

static int check_params(const FmapBasis *x, const FmapBasis *y, const ZoomOutParams *p,
                        DfmError *err) {
    if (!p) return dfm_error_set(err, "fmap_zoomout: no parameters");
    if (!x || !y || !x->evecs || !y->evecs)
        return dfm_error_set(err, "fmap_zoomout: missing spectral basis");
    int kmax = x->ld < y->ld ? x->ld : y->ld;
    if (p->k_init < 1 || p->k_final < p->k_init || p->k_final > kmax)
        return dfm_error_set(err,
                             "fmap_zoomout: need 1 <= k_init (%d) <= k_final (%d) <= %d "
                             "(eigenvectors stored for both shapes)",
                             p->k_init, p->k_final, kmax);
    if (p->step < 1) return dfm_error_set(err, "fmap_zoomout: step must be >= 1 (got %d)", p->step);
    if (p->n_samples < 0) return dfm_error_set(err, "fmap_zoomout: n_samples must be >= 0 (got %d)", p->n_samples);
    if (p->n_clusters < 0) return dfm_error_set(err, "fmap_zoomout: n_clusters must be >= 0 (got %d)", p->n_clusters);
    return 0;
}

// The rows of n random vertices (fixed seed) of b's first k columns, as a basis without mass
// (so that C is fitted by least squares on them). rows (n, k) is allocated by the caller.
static FmapBasis sample_basis(double *rows, const FmapBasis *b, int n, int k, uint64_t seed, int *idx) {
    Rng rng;
    rng_seed(&rng, seed);
    for (int v = 0; v < b->nv; v++) idx[v] = v;
    for (int i = 0; i < n; i++) {  // partial Fisher-Yates: the first n entries are the sample
        int j = i + (int)rng_below(&rng, (uint64_t)(b->nv - i));
        int t = idx[i];
        idx[i] = idx[j], idx[j] = t;
    }
    for (int i = 0; i < n; i++) memcpy(rows + (size_t)i * k, b->evecs + (size_t)idx[i] * b->ld, sizeof(double) * k);
    FmapBasis s = {n, k, rows, NULL, NULL};
    return s;
}

// The point map of C (k, k) into p2p: warm-started from p2p's current content when warm
// (it must then hold a valid map), by brute force otherwise.
static int search(int *p2p, const double *c, int k, const FmapBasis *x, const FmapBasis *y,
                  const FmapNNClusters *cl, int warm, DfmError *err) {
    if (warm && cl) {
        return fmap_pointmap_from_C_warm(p2p, c, k, k, x, y, cl, p2p, NULL, err);
    }
    return fmap_pointmap_from_C(p2p, c, k, k, x, y, err);
}

// Runs the iterations from C of size k_init held in `c` (capacity k_final²), on the bases
// given, and leaves C of size k_final in `c` and (if final_map) its point map in p2p (V_y).
// have_map: p2p already holds the point map of the initial C.
static int zoomout_iterate(double *c, int *p2p, int have_map, int final_map, const FmapBasis *x,
                           const FmapBasis *y, const ZoomOutParams *p, const FmapNNClusters *cl,
                           DfmError *err) {
    int k = p->k_init;
    if (!have_map && search(p2p, c, k, x, y, cl, 0, err)) return -1;
    while (k < p->k_final) {
        int kn = k + p->step < p->k_final ? k + p->step : p->k_final;
        if (fmap_C_from_pointmap(c, p2p, kn, kn, x, y, err)) return -1;
        k = kn;
        if ((k < p->k_final || final_map) && search(p2p, c, k, x, y, cl, 1, err)) return -1;
    }
    return 0;
}

// All iterations, then the final point map on all vertices. With sampling, the queries
// (vertices of y) are subsampled and the references (all vertices of x) kept, so an exact
// map stays exact: each sampled vertex still finds its true partner.
static int zoomout_run_clusters(double *c, int *p2p, int have_map, const FmapBasis *x, const FmapBasis *y,
                                const ZoomOutParams *p, const FmapNNClusters *cl, DfmError *err) {
    int n = p->n_samples;
    if (!(n > 0 && n < y->nv && n > p->k_final)) return zoomout_iterate(c, p2p, have_map, 1, x, y, p, cl, err);
    const int kf = p->k_final;
    double *ry = malloc(sizeof(double) * (size_t)n * kf);  // (n, k_final) sampled rows of Φ_y
    int *iy = malloc(sizeof(int) * (size_t)y->nv);
    int *ps = malloc(sizeof(int) * (size_t)n);             // (n) point map of the sampled rows
    int rc = -1;
    if (!ry || !iy || !ps) {
        dfm_error_set(err, "fmap_zoomout: out of memory for %d samples", n);
    } else {
        FmapBasis sy = sample_basis(ry, y, n, kf, 0x5A3D1E0F00000002ull ^ (uint64_t)y->nv, iy);
        if (have_map)
            for (int i = 0; i < n; i++) ps[i] = p2p[iy[i]];
        rc = zoomout_iterate(c, ps, have_map, 0, x, &sy, p, cl, err);
    }
    free(ry), free(iy), free(ps);
    if (rc) return rc;
    // One full-resolution refit at k_final: the sampled fit of a k_final² map from n rows
    // is noisy; the full point map and its C remove most of that noise.
    if (search(p2p, c, kf, x, y, cl, 0, err) || fmap_C_from_pointmap(c, p2p, kf, kf, x, y, err)) return -1;
    return search(p2p, c, kf, x, y, cl, 1, err);
}

static int zoomout_run(double *c, int *p2p, int have_map, const FmapBasis *x, const FmapBasis *y,
                       const ZoomOutParams *p, DfmError *err) {
    if (p->brute_force) return zoomout_run_clusters(c, p2p, have_map, x, y, p, NULL, err);
    if (p->clusters_x) {
        if (p->clusters_x->n != x->nv)
            return dfm_error_set(err, "fmap_zoomout: clusters_x covers %d vertices, x has %d", p->clusters_x->n, x->nv);
        return zoomout_run_clusters(c, p2p, have_map, x, y, p, p->clusters_x, err);
    }
    int m = p->n_clusters > 0 ? p->n_clusters : x->nv / 20;
    if (m < 1) m = 1;
    if (m > x->nv) m = x->nv;
    FmapNNClusters cl;
    if (fmap_nn_clusters_build_chunked(&cl, x->evecs, x->nv, x->ld, p->k_final, x->nv / m, err)) return -1;
    int rc = zoomout_run_clusters(c, p2p, have_map, x, y, p, &cl, err);
    fmap_nn_clusters_free(&cl);
    return rc;
}

static int zoomout_entry(double *c_xy_out, int *p2p_yx, const double *c_xy_init, const int *p2p_yx_init,
                         const FmapBasis *x, const FmapBasis *y, const ZoomOutParams *params, DfmError *err) {
    if (check_params(x, y, params, err)) return -1;
    size_t kf = (size_t)params->k_final;
    double *c = malloc(sizeof(double) * kf * kf);     // (k, k), k growing to k_final
    int *p2p = malloc(sizeof(int) * (size_t)y->nv);   // (V_y)
    if (!c || !p2p) {
        free(c), free(p2p);
        return dfm_error_set(err, "fmap_zoomout: out of memory (k_final=%d, V_y=%d)", params->k_final, y->nv);
    }
    memcpy(c, c_xy_init, sizeof(double) * (size_t)params->k_init * params->k_init);
    int rc = 0;
    if (p2p_yx_init) {
        for (int v = 0; v < y->nv && rc == 0; v++)
            if (p2p_yx_init[v] < 0 || p2p_yx_init[v] >= x->nv)
                rc = dfm_error_set(err, "fmap_zoomout_continue: initial map entry %d is %d, outside [0, %d)", v,
                                   p2p_yx_init[v], x->nv);
        if (rc == 0) memcpy(p2p, p2p_yx_init, sizeof(int) * (size_t)y->nv);
    }
    if (rc == 0) rc = zoomout_run(c, p2p, p2p_yx_init != NULL, x, y, params, err);
    if (rc == 0) {
        if (c_xy_out) memcpy(c_xy_out, c, sizeof(double) * kf * kf);
        if (p2p_yx) memcpy(p2p_yx, p2p, sizeof(int) * (size_t)y->nv);
    }
    free(c), free(p2p);
    return rc;
}

int fmap_zoomout(double *c_xy_out, int *p2p_yx, const double *c_xy_init, const FmapBasis *x,
                 const FmapBasis *y, const ZoomOutParams *params, DfmError *err) {
    return zoomout_entry(c_xy_out, p2p_yx, c_xy_init, NULL, x, y, params, err);
}

int fmap_zoomout_continue(double *c_xy_out, int *p2p_yx, const double *c_xy_init, const int *p2p_yx_init,
                          const FmapBasis *x, const FmapBasis *y, const ZoomOutParams *params, DfmError *err) {
    if (!p2p_yx_init) return dfm_error_set(err, "fmap_zoomout_continue: no initial point map");
    return zoomout_entry(c_xy_out, p2p_yx, c_xy_init, p2p_yx_init, x, y, params, err);
}

int fmap_zoomout_from_pointmap(double *c_xy_out, int *p2p_yx, const int *p2p_yx_init,
                               const FmapBasis *x, const FmapBasis *y,
                               const ZoomOutParams *params, DfmError *err) {
    if (check_params(x, y, params, err)) return -1;
    size_t kf = (size_t)params->k_final;
    double *c = malloc(sizeof(double) * kf * kf);
    int *p2p = malloc(sizeof(int) * (size_t)y->nv);
    if (!c || !p2p) {
        free(c), free(p2p);
        return dfm_error_set(err, "fmap_zoomout: out of memory (k_final=%d, V_y=%d)", params->k_final, y->nv);
    }
    int rc = fmap_C_from_pointmap(c, p2p_yx_init, params->k_init, params->k_init, x, y, err);
    if (rc == 0) rc = zoomout_run(c, p2p, 0, x, y, params, err);
    if (rc == 0) {
        if (c_xy_out) memcpy(c_xy_out, c, sizeof(double) * kf * kf);
        if (p2p_yx) memcpy(p2p_yx, p2p, sizeof(int) * (size_t)y->nv);
    }
    free(c), free(p2p);
    return rc;
}
