// Functional maps and point maps between two shapes, src and tgt, each with an eigenbasis
// (dfm_eigenbasis; evecs stored (V, ld), of which the first k columns are used).
//
// Directions, as dfm match writes them: a point map src -> tgt, map (V_src), sends each src
// vertex to a tgt vertex; the functional map that goes with it, C (k_src, k_tgt), takes the
// spectral coefficients of a function on tgt to those on src (C = Phi_src^+ Phi_tgt[map]),
// i.e. it carries values from tgt to src, the way composition f o map does.
#ifndef DFM_FMAP_H
#define DFM_FMAP_H

#include "dfm/common.h"

#ifdef __cplusplus
extern "C" {
#endif

// The point map of a functional map: each src vertex goes to the tgt vertex whose row of
// Phi_tgt C^T is nearest (Euclidean, exact; ties to the lower id) to its row of Phi_src.
// Inputs:  c (k_src, k_tgt); evecs_src (nv_src, ld_src), evecs_tgt (nv_tgt, ld_tgt) with
//          k_src <= ld_src, k_tgt <= ld_tgt.
// Outputs: map (nv_src), values in [0, nv_tgt). Returns 0, or -1 with err set.
DFM_API int dfm_pointmap_from_fmap(int *map, const double *c, int k_src, int k_tgt, const double *evecs_src,
                                   int nv_src, int ld_src, const double *evecs_tgt, int nv_tgt, int ld_tgt,
                                   DfmError *err);

// The functional map of a point map: C = Phi_src^T M_src Phi_tgt[map] (the M-orthogonal
// projection, exact for a bijection), or with mass_src NULL the least-squares fit
// min || Phi_src C - Phi_tgt[map] ||.
// Inputs:  map (nv_src) with values in [0, nv_tgt); mass_src (nv_src) or NULL; bases as above.
// Outputs: c (k_src, k_tgt). Returns 0, or -1 with err set (an id out of range, sizes).
DFM_API int dfm_fmap_from_pointmap(double *c, const int *map, int k_src, int k_tgt, const double *evecs_src,
                                   const double *mass_src, int nv_src, int ld_src, const double *evecs_tgt,
                                   int nv_tgt, int ld_tgt, DfmError *err);

// ZoomOut (Melzi et al., SIGGRAPH Asia 2019): from c_init (k0, k0), alternately the point map
// and the functional map of one more eigenpair (step), up to k1.
// Inputs:  c_init (k0, k0); 1 <= k0 <= k1 <= min(ld_src, ld_tgt); step >= 1; mass_src (nv_src)
//          or NULL (least-squares fits); bases as above.
// Outputs: c (k1, k1) or NULL; map (nv_src) the final point map. Returns 0, or -1 with err set.
DFM_API int dfm_zoomout(double *c, int *map, const double *c_init, int k0, int k1, int step,
                        const double *evecs_src, const double *mass_src, int nv_src, int ld_src,
                        const double *evecs_tgt, int nv_tgt, int ld_tgt, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
