// Where dfm train / eval get per-shape operators from (dataset.h's OpsProvider):
// geom_shape_operators (geom/shape_prepare.h, the path the axiomatic match takes too) through
// the on-disk op cache (geom/op_cache.h), keyed by the normalised mesh and K.
//
// Thread safety (geom_shape_operators'): ARPACK keeps its reverse-communication state in
// Fortran SAVE variables, so two eigensolves must never run at once. Cache hits are read in
// parallel; a miss (a build, with its eigensolve) runs inside one named critical section.
#ifndef DFM_TRAIN_OPS_PROVIDER_H
#define DFM_TRAIN_OPS_PROVIDER_H

#include "train/dataset.h"

typedef struct OpsProviderCtx {
    char cache_dir[4096];  // "" = the op cache default ($DFM_CACHE, ~/.cache/dfm, ...)
    int use_cache;         // 0: always build (nothing read or written)
} OpsProviderCtx;

// Fills prov (get/release) with ctx as its context; cache_dir "" or NULL = default.
void ops_provider_init(OpsProvider *prov, OpsProviderCtx *ctx, const char *cache_dir);

#endif
