// libdfm: deep functional maps for dense correspondence between non-rigid 3D shapes.
// One include for the whole public API (conventions in dfm/common.h):
//   dfm/mesh.h         meshes: read OFF/OBJ/PLY, from arrays, normalise, write
//   dfm/operators.h    cotangent Laplacian, lumped mass, Laplace-Beltrami eigenbasis
//   dfm/descriptors.h  HKS and WKS
//   dfm/fmap.h         functional maps <-> point maps, ZoomOut
//   dfm/model.h        a trained model: open a checkpoint, per-vertex features
//   dfm/match.h        matching two meshes, with or without a model (as dfm match)
//   dfm/eval.h         mean geodesic error against ground truth
// Build with `pkg-config --cflags --libs dfm` or CMake's find_package(dfm) (target dfm::dfm).
#ifndef DFM_DFM_H
#define DFM_DFM_H

#include "dfm/common.h"
#include "dfm/descriptors.h"
#include "dfm/eval.h"
#include "dfm/fmap.h"
#include "dfm/match.h"
#include "dfm/mesh.h"
#include "dfm/model.h"
#include "dfm/operators.h"

#endif
