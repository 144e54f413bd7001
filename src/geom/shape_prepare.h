// The one way from a mesh file (or a Mesh in memory) to what a model or a match needs of a
// shape: the normalised mesh and its Operators (operators.h) at K eigenpairs.
//
//   mesh file ── geom_shape_read ──────┐  mesh_read (parse + mesh_validate), mesh_normalize
//   Mesh ─────── geom_shape_from_mesh ─┤  mesh_copy, mesh_normalize
//                                      ▼
//               normalised Mesh ── geom_shape_operators ──▶ Operators at K
//                                  through the operator cache (op_cache.h) when one is
//                                  configured, else geom_operators_build_parts
//
// Two steps, not one call, because the callers need the mesh before the operators: a
// dataset (train/dataset.c) reads all its meshes first, in parallel, and fetches the
// operators later, once per training step when they are not kept (train/ops_provider.c); the
// axiomatic pair (fmap/axiomatic_shape.c) compares the two normalised meshes before deciding
// to build the target's operators at all. Both paths call exactly these functions, so a
// mesh file gives the same bytes whichever command reads it, and the same cache file.
//
// What then reads the Operators: nn/shape_ctx.h (the real-typed copies DiffusionNet needs),
// nn/input_features.h (xyz / HKS / WKS), FmapBasis (fmap/pointmap.h: the view point maps,
// ZoomOut, the losses and the axiomatic fit take). docs/architecture.md has the whole flow.
#ifndef DFM_GEOM_SHAPE_PREPARE_H
#define DFM_GEOM_SHAPE_PREPARE_H

#include "core/error.h"
#include "geom/mesh.h"
#include "geom/mesh_normalize.h"
#include "geom/op_cache.h"
#include "geom/operators.h"

// Reads path (OFF/OBJ/PLY, validated: mesh_io.h), then centres it and scales it to unit area.
// Outputs: mesh (free with mesh_free); norm (may be NULL) the transform, to undo it.
// Returns 0, or -1 with err set (mesh zeroed).
int geom_shape_read(Mesh *mesh, MeshNormalization *norm, const char *path, DfmError *err);

// The same from a mesh already in memory (validated as mesh_read leaves it; copied, then
// normalised). name (may be NULL) names the mesh in errors.
int geom_shape_from_mesh(Mesh *mesh, MeshNormalization *norm, const Mesh *src, const char *name, DfmError *err);

typedef struct ShapeOpsOptions {
    int k;                       // K eigenpairs, 1 ≤ K < V
    const OpCacheConfig *cache;  // NULL or enabled = 0: built here, nothing on disk; else
                                 // loaded from the operator cache or built and stored there
                                 // (its normalized flag, part of the key, must be 1 for a
                                 // mesh from geom_shape_read / geom_shape_from_mesh)
    OperatorsParts parts;        // OPERATORS_ALL, or OPERATORS_SPECTRUM: only area, mass,
                                 // evals, evecs kept (a cache file holds all of them: the rest
                                 // is freed after the load; without a cache it is never built)
} ShapeOpsOptions;

// What geom_shape_operators did: where the operators came from and how long it took.
typedef struct ShapeOpsInfo {
    OpCacheStatus status;       // OP_CACHE_DISABLED when built without a cache
    OperatorsTimings build;     // stage times of a build without a cache (zero otherwise)
    double cache_ms, cache_cpu_ms;  // with a cache: the load (hit), or build and write (miss)
} ShapeOpsInfo;

// The operators of a normalised mesh (from geom_shape_read / geom_shape_from_mesh; dfm
// precompute --no-normalize passes a mesh as read, with cache->normalized = 0) at K.
// A cache hit returns the bytes the build that wrote it produced, so the result is the same
// with or without a cache (op_cache.h).
// Thread safety: callable from parallel threads. Cache hits are read without a lock; every
// eigensolve (a build, or a miss) runs inside the named critical section dfm_arpack, since
// ARPACK keeps its state in Fortran SAVE variables.
// Outputs: ops (free with geom_operators_free); info (may be NULL).
// Returns 0, or -1 with err set (the cache's problems are warnings, never errors).
int geom_shape_operators(Operators *ops, ShapeOpsInfo *info, const Mesh *mesh, const ShapeOpsOptions *o,
                         DfmError *err);

#endif
