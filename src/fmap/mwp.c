// MWP point-map refinement (see mwp.h).
#include "fmap/mwp.h"

#include <stdlib.h>
#include <string.h>

#include "fmap/wavelet.h"

MwpParams fmap_mwp_defaults(void) {
    MwpParams p = {.k = 100, .n_scales = 5, .iters = 10, .clusters_x = NULL};
    return p;
}

static double max_of(const double *v, int k) {
    double m = v[0];
    for (int i = 1; i < k; i++) m = v[i] > m ? v[i] : m;
    return m;
}

int fmap_mwp_refine(double *c_xy, int *p2p_yx, const int *p2p_yx_init, const FmapBasis *x, const FmapBasis *y,
                    const MwpParams *prm, int *iters_done, DfmError *err) {
    if (iters_done) *iters_done = 0;
    if (!prm) return dfm_error_set(err, "fmap_mwp_refine: no parameters");
    const int k = prm->k, nf = prm->n_scales;
    if (!x || !y || !x->evecs || !y->evecs || !x->mass || !y->mass || !x->evals || !y->evals)
        return dfm_error_set(err, "fmap_mwp_refine: both bases need eigenvectors, mass and eigenvalues");
    if (k < 1 || k > x->ld || k > y->ld)
        return dfm_error_set(err, "fmap_mwp_refine: k=%d outside [1, %d] (eigenpairs of both shapes); compute more "
                                  "eigenpairs or lower the MWP size", k, x->ld < y->ld ? x->ld : y->ld);
    if (prm->iters < 1) return dfm_error_set(err, "fmap_mwp_refine: iters=%d must be >= 1", prm->iters);
    if (prm->clusters_x && prm->clusters_x->n != x->nv)
        return dfm_error_set(err, "fmap_mwp_refine: clusters cover %d vertices, x has %d", prm->clusters_x->n, x->nv);
    for (int v = 0; v < y->nv; v++)
        if (p2p_yx_init[v] < 0 || p2p_yx_init[v] >= x->nv)
            return dfm_error_set(err, "fmap_mwp_refine: initial map entry %d is %d, outside [0, %d)", v, p2p_yx_init[v],
                                 x->nv);
    size_t kk = (size_t)k * k;
    double *gx = malloc(sizeof(double) * (size_t)nf * k), *gy = malloc(sizeof(double) * (size_t)nf * k);
    double *kern = malloc(sizeof(double) * kk), *inv_d = malloc(sizeof(double) * k);
    double *c = malloc(sizeof(double) * kk);
    int *prev = malloc(sizeof(int) * (size_t)y->nv);
    FmapNNClusters own = {0};
    int own_built = 0, rc = -1;
    if (!gx || !gy || !kern || !inv_d || !c || !prev) {
        dfm_error_set(err, "fmap_mwp_refine: out of memory (k=%d, V_y=%d)", k, y->nv);
        goto done;
    }
    if (fmap_wavelet_filters(gx, x->evals, k, max_of(x->evals, k), nf, err) ||
        fmap_wavelet_filters(gy, y->evals, k, max_of(y->evals, k), nf, err))
        goto done;
    fmap_wavelet_kernel(kern, gx, k, gy, k, nf);
    for (int j = 0; j < k; j++) {
        double d = 0;
        for (int s = 0; s < nf; s++) d += gx[(size_t)s * k + j] * gx[(size_t)s * k + j];
        inv_d[j] = d > 1e-12 ? 1.0 / d : 0.0;  // d = 1 on [0, λ_max] (Parseval)
    }
    const FmapNNClusters *cl = prm->clusters_x;
    if (!cl) {
        int m = x->nv / 20 > 0 ? x->nv / 20 : 1;
        if (fmap_nn_clusters_build(&own, x->evecs, x->nv, x->ld, k, m, err)) goto done;
        own_built = 1;
        cl = &own;
    }
    if (p2p_yx != p2p_yx_init) memcpy(p2p_yx, p2p_yx_init, sizeof(int) * (size_t)y->nv);
    for (int it = 0; it < prm->iters; it++) {
        if (fmap_C_from_pointmap(c, p2p_yx, k, k, x, y, err)) goto done;
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) c[(size_t)i * k + j] *= kern[(size_t)i * k + j] * inv_d[j];
        memcpy(prev, p2p_yx, sizeof(int) * (size_t)y->nv);
        if (fmap_pointmap_from_C_warm(p2p_yx, c, k, k, x, y, cl, p2p_yx, NULL, err)) goto done;
        if (iters_done) *iters_done = it + 1;
        if (!memcmp(prev, p2p_yx, sizeof(int) * (size_t)y->nv)) break;  // converged
    }
    if (c_xy) memcpy(c_xy, c, sizeof(double) * kk);
    rc = 0;
done:
    if (own_built) fmap_nn_clusters_free(&own);
    free(gx), free(gy), free(kern), free(inv_d), free(c), free(prev);
    return rc;
}
