// Pruning the operator cache (geom/op_cache.h): what no dfm will open again.
//
// The cache only grows: every mesh, K and key version gets its own file, and nothing deletes
// them (a FAUST_r + SMAL_r working directory holds a few GB after some trainings). This removes,
// from the cache directory the config resolves to:
//   - "<16 hex digits>.dfmops": the file format before version 2, which no dfm reads;
//   - "<name>.tmp.XXXXXX": temporary files of writes that were killed before their rename
//     (core/atomic_file.h), once older than OP_CACHE_PRUNE_TMP_AGE_S (a younger one may be a
//     concurrent writer's file in progress);
//   - with older_than_s ≥ 0, "<16 hex digits>.ops.safetensors" files not used for longer than
//     that: a cache hit refreshes the file's modification time (op_cache_touch), so the age is
//     the time since the file was last written or read by dfm; stale keys (an old key
//     version, a mesh since edited) age out this way.
// Anything else in the directory (other names, subdirectories, symlinks) is left alone, so a
// cache pointed at a shared directory by mistake loses nothing but dfm's own files.
// Removing a file another process is reading is safe on POSIX (it keeps its open file); a
// later request for it is a miss and rebuilds it.
#ifndef DFM_GEOM_OP_CACHE_PRUNE_H
#define DFM_GEOM_OP_CACHE_PRUNE_H

#include "core/error.h"
#include "geom/op_cache.h"

enum { OP_CACHE_PRUNE_TMP_AGE_S = 3600 };

typedef struct OpCachePruneStats {
    int removed_old_format, removed_tmp, removed_unused;  // files removed, by reason
    long long bytes_removed;
    int kept;                                             // cache files kept
    long long bytes_kept;
} OpCachePruneStats;

// Inputs: cfg (NULL: defaults; its dir decides the directory), older_than_s (< 0: keep every
// current-format file), now_s (the reference time, seconds since the epoch: time(NULL); a
// parameter so tests need no clock). Output: *stats (zeroed first).
// Returns 0 (a missing directory is an empty cache), or -1 with err set when the directory
// cannot be read or a file cannot be removed (the message names it; files removed before stay
// removed and are counted).
int op_cache_prune(const OpCacheConfig *cfg, long long older_than_s, long long now_s, OpCachePruneStats *stats,
                   DfmError *err);

// Sets path's modification time to now (best effort: a read-only cache stays as it is). Called
// on every cache hit, so pruning by age removes the least recently used files.
void op_cache_touch(const char *path);

#endif
