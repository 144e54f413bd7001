// Point maps <-> functional maps (conventions in pointmap.h); the nearest-neighbour
// searches they run are in nn_search.c.
#include "fmap/pointmap.h"

#include "fmap/nn_tree.h"
#include "geom/blas_fixed.h"

#include <lapacke.h>
#include <stdlib.h>

static int check_basis(const FmapBasis *b, int k, const char *fn, const char *name, DfmError *err) {
    if (!b || !b->evecs || b->nv < 1)
        return dfm_error_set(err, "%s: basis %s is empty (nv=%d)", fn, name, b ? b->nv : 0);
    if (k < 1 || k > b->ld)
        return dfm_error_set(err, "%s: k_%s=%d is outside [1, %d] (the eigenvectors stored for %s)", fn,
                             name, k, b->ld, name);
    return 0;
}

int fmap_pointmap_from_C(int *p2p_yx, const double *c_xy, int k_y, int k_x, const FmapBasis *x,
                         const FmapBasis *y, DfmError *err) {
    if (check_basis(x, k_x, "fmap_pointmap_from_C", "x", err) ||
        check_basis(y, k_y, "fmap_pointmap_from_C", "y", err))
        return -1;
    double *emb_x = malloc(sizeof(double) * (size_t)x->nv * k_y);  // (V_x, k_y) = Φ_x C_xyᵀ
    if (!emb_x) return dfm_error_set(err, "fmap_pointmap_from_C: out of memory (%d x %d)", x->nv, k_y);
    blas_fixed_dgemm(0, 1, x->nv, k_y, k_x, 1.0, x->evecs, x->ld, c_xy, k_x, 0.0, emb_x, k_y);
    // Large meshes: the exact tree search (nn_tree.h) where it costs less than the brute force
    // (measured on a sample of the queries), the same neighbours either way.
    int rc = fmap_nn_search_auto(p2p_yx, NULL, y->evecs, y->nv, y->ld, emb_x, x->nv, k_y, k_y, NULL, err);
    free(emb_x);
    return rc;
}

int fmap_C_from_pointmap(double *c_xy, const int *p2p_yx, int k_y, int k_x, const FmapBasis *x,
                         const FmapBasis *y, DfmError *err) {
    if (check_basis(x, k_x, "fmap_C_from_pointmap", "x", err) ||
        check_basis(y, k_y, "fmap_C_from_pointmap", "y", err))
        return -1;
    for (int v = 0; v < y->nv; v++)
        if (p2p_yx[v] < 0 || p2p_yx[v] >= x->nv)
            return dfm_error_set(err,
                                 "fmap_C_from_pointmap: point map entry %d is %d, outside [0, %d) "
                                 "(vertices of x)",
                                 v, p2p_yx[v], x->nv);
    const int nv = y->nv;
    double *g = malloc(sizeof(double) * (size_t)nv * k_x);  // (V_y, k_x) = Φ_x[p2p_yx] (M_y-scaled)
    if (!g) return dfm_error_set(err, "fmap_C_from_pointmap: out of memory (%d x %d)", nv, k_x);
    for (int v = 0; v < nv; v++) {
        const double *src = x->evecs + (size_t)p2p_yx[v] * x->ld;
        double w = y->mass ? y->mass[v] : 1.0;
        double *dst = g + (size_t)v * k_x;
        for (int t = 0; t < k_x; t++) dst[t] = w * src[t];
    }
    // c_xy = Φ_yᵀ g  (k_y, k_x)
    const int oom = blas_fixed_dgemm(1, 0, k_y, k_x, nv, 1.0, y->evecs, y->ld, g, k_x, 0.0, c_xy, k_x);
    free(g);
    if (oom) return dfm_error_set(err, "fmap_C_from_pointmap: out of memory (%d x %d partials)", k_y, k_x);
    if (y->mass) return 0;
    // Least squares through the normal equations (Φ_yᵀΦ_y) C = Φ_yᵀ Φ_x[p2p]; Φ_y is
    // M-orthonormal, so Φ_yᵀΦ_y is as well conditioned as the mass is uniform.
    double *n = malloc(sizeof(double) * (size_t)k_y * k_y);  // (k_y, k_y)
    if (!n) return dfm_error_set(err, "fmap_C_from_pointmap: out of memory (%d x %d)", k_y, k_y);
    if (blas_fixed_dgemm(1, 0, k_y, k_y, nv, 1.0, y->evecs, y->ld, y->evecs, y->ld, 0.0, n, k_y)) {
        free(n);
        return dfm_error_set(err, "fmap_C_from_pointmap: out of memory (%d x %d partials)", k_y, k_y);
    }
    int info = blas_fixed_dposv(LAPACK_ROW_MAJOR, 'U', k_y, k_x, n, k_y, c_xy, k_x);
    free(n);
    if (info != 0)
        return dfm_error_set(err,
                             "fmap_C_from_pointmap: Φ_yᵀΦ_y (k_y=%d) is not positive definite "
                             "(LAPACK dposv info=%d): the eigenvectors of y are degenerate",
                             k_y, (int)info);
    return 0;
}


int fmap_pointmap_from_C_warm(int *p2p_yx, const double *c_xy, int k_y, int k_x, const FmapBasis *x,
                              const FmapBasis *y, const FmapNNClusters *cl, const int *guess,
                              FmapNNWarmStats *stats, DfmError *err) {
    if (check_basis(x, k_x, "fmap_pointmap_from_C_warm", "x", err) ||
        check_basis(y, k_y, "fmap_pointmap_from_C_warm", "y", err))
        return -1;
    double *emb_x = malloc(sizeof(double) * (size_t)x->nv * k_y);  // (V_x, k_y) = Φ_x C_xyᵀ
    if (!emb_x) return dfm_error_set(err, "fmap_pointmap_from_C_warm: out of memory (%d x %d)", x->nv, k_y);
    blas_fixed_dgemm(0, 1, x->nv, k_y, k_x, 1.0, x->evecs, x->ld, c_xy, k_x, 0.0, emb_x, k_y);
    int rc = fmap_nn_search_warm(p2p_yx, y->evecs, y->nv, y->ld, emb_x, x->nv, k_y, k_y, cl, guess, stats, err);
    free(emb_x);
    return rc;
}
