// libdfm, the public C API of dfm: what every header of it uses.
//
// Conventions of the whole API (the libigl style: plain arrays, explicit sizes):
//  - Arrays are row-major and caller-allocated; each function's comment gives their shapes,
//    e.g. (V, 3) is V rows of 3 values. V: vertices of a mesh, F: faces, K: eigenpairs.
//  - Vertex ids are 0-based ints. A point map src -> tgt has one entry per src vertex.
//  - Fallible functions take a DfmError *err last and return 0 (or a handle, or a count) on
//    success, -1 (or NULL) on failure with err->msg saying what failed, naming the file, the
//    line or the value, and what to do. err may be NULL. The first error wins: a DfmError that
//    already failed keeps its message, so zero it (DfmError err = {0};) before each call whose
//    message you want to read. Nothing in libdfm exits the program or prints errors.
//  - Handles (DfmMesh, DfmModel) are opaque; free each with its *_free function (NULL is fine).
//  - Not thread-safe: the eigensolver (ARPACK) keeps global state, so calls that compute
//    eigenpairs (dfm_eigenbasis, dfm_model_features, dfm_match) must not run concurrently.
//    dfm uses OpenMP threads inside calls (OMP_NUM_THREADS sets how many).
#ifndef DFM_COMMON_H
#define DFM_COMMON_H

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

// Marks the functions libdfm exports; everything else in the library is hidden.
#define DFM_API __attribute__((visibility("default")))

#define DFM_VERSION_MAJOR 0
#define DFM_VERSION_MINOR 1
#define DFM_VERSION_PATCH 0

// The first error of a call: failed is set, msg is a NUL-terminated message.
typedef struct DfmError {
    bool failed;
    char msg[1024];
} DfmError;

// Flags of dfm_match and dfm_model_features.
enum {
    // Neither read nor write the operator cache (eigenbases are always computed). By default
    // they are read from, or written to, the cache dfm match uses: the model's data.cache_dir,
    // else $DFM_CACHE, else $XDG_CACHE_HOME/dfm, else ~/.cache/dfm. Same numbers either way.
    DFM_NO_CACHE = 1,
};

// "MAJOR.MINOR.PATCH" of the library (may differ from the header's DFM_VERSION_* when an
// application runs against another build).
DFM_API const char *dfm_version(void);

#ifdef __cplusplus
}
#endif

#endif
