// A trained dfm model (a checkpoint of dfm train, e.g. checkpoints/faust_r_unsupervised.
// safetensors): its DiffusionNet computes per-vertex features; dfm_match uses it to match.
//
// The checkpoint carries its config (network, input features, FM layer, eigenpairs K =
// model.k_eig, the ZoomOut of its evaluation); meshes need more than K vertices. Features are
// computed on a copy of the mesh centred and scaled to unit area, with the mesh's operators
// from the operator cache (flags below). Opening a model whose train.threads is set sets the
// OpenMP and OpenBLAS thread counts to it (features are bit-exact per thread count).
// Limits: features are single precision (the network's); one model must not be used from
// two threads at once.
#ifndef DFM_MODEL_H
#define DFM_MODEL_H

#include "dfm/common.h"
#include "dfm/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct DfmModel DfmModel;

// Returns the model, or NULL with err naming the file and the problem (not a checkpoint,
// truncated, a config this build does not know).
DFM_API DfmModel *dfm_model_open(const char *path, DfmError *err);
DFM_API void dfm_model_free(DfmModel *model);

// P, the width of the features (model.out_features).
DFM_API int dfm_model_num_features(const DfmModel *model);
// K, the eigenpairs the network and the matching use (model.k_eig): meshes need V > K.
DFM_API int dfm_model_num_eigenpairs(const DfmModel *model);

// The network's per-vertex features of a mesh.
// Inputs:  flags: 0 or DFM_NO_CACHE (dfm/common.h).
// Outputs: features (V, P), P = dfm_model_num_features. Returns 0, or -1 with err set.
DFM_API int dfm_model_features(float *features, DfmModel *model, const DfmMesh *mesh, int flags, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
