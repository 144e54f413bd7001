// Atomic file replacement: write to a unique temporary file beside the target, then rename
// it over the target, so a reader (or a crash) never sees half a file.
//
// Usage:
//   AtomicFile af;
//   if (atomic_file_open(&af, path, "wb", err)) return -1;
//   ... fwrite / fprintf to af.f ...
//   if (my own failure) { atomic_file_abort(&af); return dfm_error_set(err, ...); }
//   return atomic_file_commit(&af, err);   // checks every write that went to af.f
//
// Guarantees (POSIX rename within one directory):
// - path holds either its old content (or stays absent) or the complete new content, never
//   a mixture; the new file is fsync'd before the rename, so this also holds after a crash
//   or power loss. With sync_dir set, the directory is fsync'd after the rename as well, so
//   the new content is what survives a power loss once commit has returned 0.
// - Every failure (open, write, flush, fsync, close, rename) removes the temporary file and
//   leaves an existing file at path untouched. Only a process killed between open and
//   commit leaves a "<path>.tmp.XXXXXX" file behind (never a partial file at path).
// - The temporary name is unique (mkstemp), so several processes or threads may write the
//   same path at once: each writes its own temporary file and the last rename wins with a
//   complete file (used by the operator cache, which concurrent runs share).
// - The new file has mode 0644 whatever the umask; a symlink at path is replaced by a
//   regular file (the link itself is renamed over, not its target).
// No global state: distinct AtomicFile values may be used from different threads.
#ifndef DFM_CORE_ATOMIC_FILE_H
#define DFM_CORE_ATOMIC_FILE_H

#include <stdbool.h>
#include <stdio.h>

#include "core/error.h"

typedef struct AtomicFile {
    FILE *f;        // the stream to write to (the temporary file); NULL when not open
    char *tmp;      // malloc'd name of the temporary file, "<path>.tmp.XXXXXX"
    char *path;     // malloc'd copy of the target path
    bool sync_dir;  // false after open; set it to also fsync the directory after the rename
} AtomicFile;

// Creates a unique temporary file "<path>.tmp.XXXXXX" in path's directory and opens it.
// Inputs:  path  the file to create or replace (its directory must exist and be writable)
//          mode  an fdopen mode for writing: "w" or "wb" (must start with 'w')
// Outputs: *af   open on success (write to af->f, then commit or abort); zeroed on failure,
//                so atomic_file_abort(af) is always safe afterwards.
// Returns 0, or -1 with err naming path, the system's reason and what to check.
int atomic_file_open(AtomicFile *af, const char *path, const char *mode, DfmError *err);

// Finishes the file: checks the stream's error flag, fflush, fsync, fclose, then renames the
// temporary file over path (and fsyncs the directory when af->sync_dir). On any failure the
// temporary file is removed and an existing file at path is left untouched. A failed
// directory fsync after a successful rename is ignored (the new file is already in place).
// Inputs:  af    open (from atomic_file_open); always closed, freed and zeroed on return
// Returns 0, or -1 with err naming path and the step that failed.
int atomic_file_commit(AtomicFile *af, DfmError *err);

// Gives up: closes and removes the temporary file, frees and zeroes af. path is untouched.
// Safe on a zeroed AtomicFile, after a failed open and after commit (then it does nothing).
// Preserves errno, so a caller may report the error that made it abort afterwards.
void atomic_file_abort(AtomicFile *af);

#endif
