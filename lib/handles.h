// What libdfm's opaque handles hold (include/dfm/mesh.h, include/dfm/model.h); internal to
// lib/, never installed.
#ifndef DFM_LIB_HANDLES_H
#define DFM_LIB_HANDLES_H

#include "geom/mesh.h"
#include "train/pipeline.h"

struct DfmMesh {
    Mesh m;  // validated (mesh_validate), as read or given
};

struct DfmModel {
    PipelineModel pm;  // config, network with weights, evaluation-mode graph
};

#endif
