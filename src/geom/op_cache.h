// On-disk cache of per-mesh operators (operators.h), so a dataset's eigenbases are computed
// once.
//
// Where: cfg->dir if set (the --cache DIR option), else $DFM_CACHE, else
// $XDG_CACHE_HOME/dfm, else $HOME/.cache/dfm (created with its parents when missing).
// Disabled entirely (no read, no write) with cfg->enabled = 0 (--no-cache).
//
// Key: a 64-bit hash (core/hash.h) of the vertex coordinates (bit patterns) and faces of the
// mesh as given, K, the caller's normalisation flag, the key version and the build parameters
// that change the result (eigen tolerance, gradient regulariser). The file is
// "<dir>/<key as 16 hex digits>.ops.safetensors". (The key also names an eigenbasis in
// functional-map files, fmap/fmap_file.h; it does not change with the file format.)
//
// File: a safetensors file (core/safetensors.h, the container of the checkpoints), with the
// dfm.checksum entry over all its bytes. Metadata: format "dfm operators", format_version
// (OP_CACHE_FORMAT_VERSION), key (16 hex digits), nv, nf, k, normalized (0 or 1). Tensors, in
// this order: area F64 (1), mass F64 (V), L.rowptr I32 (V+1), L.colind I32 (nnz), L.val F64
// (nnz), evals F64 (K), evecs F64 (V, K), frames F64 (V, 9), gradX.rowptr / .colind / .val and
// gradY.rowptr / .colind / .val as L's.
// A file is used only when every check passes: the safetensors layout and checksum (present),
// the format name and version, the key, V/F/K equal to the request, every tensor with its dtype
// and the shape the counts imply, and well-formed CSR arrays. Otherwise a warning names the
// file and the failed check and the operators are rebuilt and the file rewritten. Files of the
// format before it (version 1, "<key>.dfmops", a binary header) are not read: the new name
// makes them stale files that nothing opens (op_cache_prune.h deletes them), and one under the new name is
// refused as the old format and rebuilt. A hit returns exactly the bytes that were stored, so it
// is bit-identical to the build that wrote it (and the build is deterministic).
//
// Writes are atomic: a uniquely named temporary file in the same directory, renamed over the
// final name; two processes racing on one mesh both write complete files and the last rename
// wins, so a reader never sees a torn file. A write failure (read-only or full disk, a directory
// where the file belongs) is only a warning: the operators are still returned, with the status
// OP_CACHE_NOT_STORED.
#ifndef DFM_GEOM_OP_CACHE_H
#define DFM_GEOM_OP_CACHE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "core/error.h"
#include "geom/mesh.h"
#include "geom/operators.h"

#define OP_CACHE_FORMAT_VERSION 2u  // of the file; 1 was the binary .dfmops format

typedef struct OpCacheConfig {
    const char *dir;  // NULL or "": the default directory described above
    int enabled;      // 0: always build, never touch the disk
    int normalized;   // part of the key: 1 when the caller normalised the mesh
    // Warnings (corrupt file, failed write): NULL prints "dfm: warning: <msg>" to stderr.
    void (*warn)(void *ctx, const char *msg);
    void *warn_ctx;
} OpCacheConfig;

typedef enum OpCacheStatus {
    OP_CACHE_DISABLED = 0,  // built, cache not used
    OP_CACHE_HIT,           // loaded from the cache file
    OP_CACHE_MISS,          // no file: built and written
    OP_CACHE_REBUILT,       // a file existed but failed a check: rebuilt and rewritten
    OP_CACHE_NOT_STORED,    // built, but not cached: the cache directory or file could not be
                            // written (full or read-only disk, a directory in the file's place;
                            // a warning says which)
} OpCacheStatus;

// Defaults: default directory, enabled, normalized = 1, warnings to stderr.
void op_cache_default_config(OpCacheConfig *cfg);

// The directory that cfg resolves to, without creating it. Returns 0, or -1 with err set
// when no directory can be determined (no DFM_CACHE, XDG_CACHE_HOME or HOME).
int op_cache_dir(const OpCacheConfig *cfg, char *buf, size_t n, DfmError *err);

// The key of (mesh, K, normalised flag).
uint64_t op_cache_key(const Mesh *m, int k, int normalized);

// "<dir>/<key>.ops.safetensors" for this request. Returns 0 or -1 with err set.
int op_cache_path(const OpCacheConfig *cfg, const Mesh *m, int k, char *buf, size_t n, DfmError *err);

// Loads the operators of m with K eigenpairs from the cache, or builds (geom_operators_build)
// and stores them. Inputs: cfg (NULL: defaults), m, k. Outputs: out (free with
// geom_operators_free), *status (may be NULL). Returns 0, or -1 with err set when the build
// fails (cache problems are warnings, never errors).
int op_cache_load_or_build(const OpCacheConfig *cfg, const Mesh *m, int k, Operators *out, OpCacheStatus *status,
                           DfmError *err);

// ---- the file format itself (used by the function above; exposed for tests and tools) ----

// Writes ops atomically to path with the given key, mesh face count and flags.
int op_cache_write_file(const char *path, uint64_t key, int nf, int normalized, const Operators *ops, DfmError *err);

// Reads path, checking everything against (key, nv, nf, k). Returns 0 with out filled, or -1
// with err naming the file and the failed check (out zeroed).
// A FIFO, directory or device at path is refused (without blocking) as not a regular file.
int op_cache_read_file(const char *path, uint64_t key, int nv, int nf, int k, Operators *out, DfmError *err);
// The same on the file's bytes in memory (size bytes; path names them in messages). Used by
// op_cache_read_file's checks and by the fuzz target.
int op_cache_read_bytes(const uint8_t *bytes, size_t size, const char *path, uint64_t key, int nv, int nf, int k,
                        Operators *out, DfmError *err);

#endif
