// Matching two meshes: the point map src -> tgt that `dfm match SRC TGT [--model CKPT]
// [--zoomout K0:K1]` writes, computed by the same code (train/match.h), so the same meshes
// give the same map, byte for byte.
//
// Without a model, the axiomatic method: WKS descriptors -> functional map (descriptor
// preservation, Laplacian and descriptor commutativity, orientation preservation; k = 35) ->
// point map -> optional ZoomOut. With a model, the learned pipeline of dfm eval: operators ->
// input features -> DiffusionNet -> FM layer -> point map -> optional ZoomOut.
// Both meshes are centred and scaled to unit area first (copies; the handles are unchanged).
// Eigenbases come from the operator cache unless flags has DFM_NO_CACHE (dfm/common.h).
#ifndef DFM_MATCH_H
#define DFM_MATCH_H

#include "dfm/common.h"
#include "dfm/mesh.h"
#include "dfm/model.h"

#ifdef __cplusplus
extern "C" {
#endif

// Inputs:  src, tgt meshes (may be the same handle); model or NULL (axiomatic);
//          zoomout_k0, zoomout_k1: -1, -1 for dfm match's default (with a model its
//          eval.zoomout, without none), 0, 0 for no ZoomOut, else ZoomOut from k0 to k1
//          (2 <= k0 <= k1 <= 1024, k1 below both vertex counts; with a model k0 <= its fmap.k
//          and k1 <= its model.k_eig: the rule of `dfm match --zoomout K0:K1`); flags 0 or
//          DFM_NO_CACHE.
// Outputs: map (V_src): the tgt vertex of each src vertex.
// Returns 0, or -1 with err set (bad ranges, a mesh with too few vertices, solver failure).
DFM_API int dfm_match(int *map, const DfmMesh *src, const DfmMesh *tgt, DfmModel *model, int zoomout_k0,
                      int zoomout_k1, int flags, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
