// Evaluating a point map against ground-truth correspondences: the mean geodesic error of
// the field's protocol (docs/math.md, "The evaluation protocol"), as `dfm match --gt` and
// `dfm eval` report it.
//
// For ground truth gt_src[i] <-> gt_tgt[i] (i < n), the error of point i is
// d_tgt(map[gt_src[i]], gt_tgt[i]) / sqrt(area(tgt)), d_tgt the geodesic distance on tgt
// (heat method, Crane et al. 2013, on a copy of tgt scaled to unit area); the pair's score is
// the mean over the n points, x100.
#ifndef DFM_EVAL_H
#define DFM_EVAL_H

#include "dfm/common.h"
#include "dfm/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

// Inputs:  map (nv_src) src -> tgt with values in [0, V_tgt); tgt the target mesh;
//          gt_src, gt_tgt (n) 0-based vertex ids of src and tgt (a .vts file's ids minus 1).
// Outputs: *mean_x100 the mean error x100; errors (n) each point's error (not x100), or NULL.
// Returns 0, or -1 with err set (an id out of range, the geodesic solver failed).
DFM_API int dfm_geodesic_error(double *mean_x100, double *errors, const int *map, int nv_src, const DfmMesh *tgt,
                               const int *gt_src, const int *gt_tgt, int n, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
