// libdfm: the mean geodesic error of a point map (include/dfm/eval.h) over fmap/eval.h, on
// the target scaled to unit area as dfm match --gt evaluates it.
#include "dfm/eval.h"

#include "fmap/eval.h"
#include "geom/mesh_normalize.h"
#include "lib/handles.h"

DFM_API int dfm_geodesic_error(double *mean_x100, double *errors, const int *map, int nv_src, const DfmMesh *tgt,
                               const int *gt_src, const int *gt_tgt, int n, DfmError *err) {
    if (!mean_x100 || !map || !tgt || !gt_src || !gt_tgt || n < 1 || nv_src < 1)
        return dfm_error_set(err, "dfm_geodesic_error: need a map (nv_src = %d), a target and n = %d >= 1 "
                                  "ground-truth points", nv_src, n);
    for (int i = 0; i < nv_src; i++)
        if (map[i] < 0 || map[i] >= tgt->m.nv)
            return dfm_error_set(err, "dfm_geodesic_error: map[%d] = %d is not a vertex of the target (%d vertices)", i,
                                 map[i], tgt->m.nv);
    Mesh mn = {0};
    if (mesh_copy(&mn, &tgt->m)) return dfm_error_set(err, "dfm_geodesic_error: out of memory");
    FmapGeoTable tab = {0};
    int rc = mesh_normalize(&mn, NULL, err) || fmap_geo_table_build(&tab, &mn, gt_tgt, n, err) ||
             fmap_eval_pair(errors, mean_x100, map, nv_src, gt_src, gt_tgt, n, &tab, err);
    fmap_geo_table_free(&tab);
    mesh_free(&mn);
    return rc ? -1 : 0;
}
