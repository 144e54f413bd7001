// libdfm: functional maps <-> point maps and ZoomOut (include/dfm/fmap.h) over
// fmap/pointmap.h and fmap/zoomout.h. Internally x = tgt and y = src: C_xy is C_tgt->src and
// p2p_yx the point map src -> tgt (pointmap.h's directions).
#include "dfm/fmap.h"

#include "fmap/pointmap.h"
#include "fmap/zoomout.h"

static int check_basis(const char *fn, const char *which, const double *evecs, int nv, int ld, int k, DfmError *err) {
    if (!evecs) return dfm_error_set(err, "%s: the %s basis is NULL", fn, which);
    if (nv < 1 || ld < 1 || k < 1 || k > ld)
        return dfm_error_set(err, "%s: %s basis: nv = %d, ld = %d, k = %d (need nv, ld >= 1 and 1 <= k <= ld)", fn,
                             which, nv, ld, k);
    return 0;
}

DFM_API int dfm_pointmap_from_fmap(int *map, const double *c, int k_src, int k_tgt, const double *evecs_src,
                                   int nv_src, int ld_src, const double *evecs_tgt, int nv_tgt, int ld_tgt,
                                   DfmError *err) {
    const char *fn = "dfm_pointmap_from_fmap";
    if (check_basis(fn, "source", evecs_src, nv_src, ld_src, k_src, err) ||
        check_basis(fn, "target", evecs_tgt, nv_tgt, ld_tgt, k_tgt, err))
        return -1;
    if (!map || !c) return dfm_error_set(err, "%s: map and c must not be NULL", fn);
    FmapBasis x = {.nv = nv_tgt, .ld = ld_tgt, .evecs = evecs_tgt};
    FmapBasis y = {.nv = nv_src, .ld = ld_src, .evecs = evecs_src};
    return fmap_pointmap_from_C(map, c, k_src, k_tgt, &x, &y, err) ? -1 : 0;
}

DFM_API int dfm_fmap_from_pointmap(double *c, const int *map, int k_src, int k_tgt, const double *evecs_src,
                                   const double *mass_src, int nv_src, int ld_src, const double *evecs_tgt,
                                   int nv_tgt, int ld_tgt, DfmError *err) {
    const char *fn = "dfm_fmap_from_pointmap";
    if (check_basis(fn, "source", evecs_src, nv_src, ld_src, k_src, err) ||
        check_basis(fn, "target", evecs_tgt, nv_tgt, ld_tgt, k_tgt, err))
        return -1;
    if (!map || !c) return dfm_error_set(err, "%s: c and map must not be NULL", fn);
    FmapBasis x = {.nv = nv_tgt, .ld = ld_tgt, .evecs = evecs_tgt};
    FmapBasis y = {.nv = nv_src, .ld = ld_src, .evecs = evecs_src, .mass = mass_src};
    return fmap_C_from_pointmap(c, map, k_src, k_tgt, &x, &y, err) ? -1 : 0;
}

DFM_API int dfm_zoomout(double *c, int *map, const double *c_init, int k0, int k1, int step,
                        const double *evecs_src, const double *mass_src, int nv_src, int ld_src,
                        const double *evecs_tgt, int nv_tgt, int ld_tgt, DfmError *err) {
    const char *fn = "dfm_zoomout";
    if (check_basis(fn, "source", evecs_src, nv_src, ld_src, k1, err) ||
        check_basis(fn, "target", evecs_tgt, nv_tgt, ld_tgt, k1, err))
        return -1;
    if (!map || !c_init) return dfm_error_set(err, "%s: map and c_init must not be NULL", fn);
    if (k0 < 1 || k0 > k1 || step < 1)
        return dfm_error_set(err, "%s: k0 = %d, k1 = %d, step = %d: need 1 <= k0 <= k1 and step >= 1", fn, k0, k1,
                             step);
    FmapBasis x = {.nv = nv_tgt, .ld = ld_tgt, .evecs = evecs_tgt};
    FmapBasis y = {.nv = nv_src, .ld = ld_src, .evecs = evecs_src, .mass = mass_src};
    ZoomOutParams zp = {.k_init = k0, .k_final = k1, .step = step};
    return fmap_zoomout(c, map, c_init, &x, &y, &zp, err) ? -1 : 0;
}
