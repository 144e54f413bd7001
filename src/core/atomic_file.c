// Atomic file replacement (see atomic_file.h).
#include "core/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define TMP_SUFFIX ".tmp.XXXXXX"

static void free_names(AtomicFile *af) {
    free(af->tmp);
    free(af->path);
    memset(af, 0, sizeof *af);
}

int atomic_file_open(AtomicFile *af, const char *path, const char *mode, DfmError *err) {
    DFM_ASSERT(af && path && mode, "atomic_file_open needs af, path and mode");
    DFM_ASSERT(mode[0] == 'w', "atomic_file_open: mode '%s' is not a write mode", mode);
    memset(af, 0, sizeof *af);
    if (!*path) return dfm_error_set(err, "cannot write a file with an empty name");
    size_t n = strlen(path);
    af->path = malloc(n + 1);
    af->tmp = malloc(n + sizeof TMP_SUFFIX);
    if (!af->path || !af->tmp) {
        free_names(af);
        return dfm_error_set(err, "%s: out of memory", path);
    }
    memcpy(af->path, path, n + 1);
    memcpy(af->tmp, path, n);
    memcpy(af->tmp + n, TMP_SUFFIX, sizeof TMP_SUFFIX);
    int fd = mkstemp(af->tmp);
    if (fd < 0) {
        int e = errno;
        free_names(af);
        return dfm_error_set(err,
                             "%s: cannot create a temporary file beside it (%s): check that the directory "
                             "exists and is writable",
                             path, strerror(e));
    }
    (void)fchmod(fd, 0644);  // mkstemp creates 0600; outputs are ordinary readable files
    af->f = fdopen(fd, mode);
    if (!af->f) {
        int e = errno;
        close(fd);
        unlink(af->tmp);
        free_names(af);
        return dfm_error_set(err, "%s: cannot open a stream on the temporary file (%s)", path, strerror(e));
    }
    return 0;
}

// fsync of the directory holding path, so the rename itself survives a power loss.
static void sync_parent_dir(const char *path) {
    const char *slash = strrchr(path, '/');
    char *dir = NULL;
    const char *d = ".";
    if (slash) {
        size_t len = slash == path ? 1 : (size_t)(slash - path);  // "/x" → "/"
        dir = malloc(len + 1);
        if (!dir) return;
        memcpy(dir, path, len);
        dir[len] = '\0';
        d = dir;
    }
    int dfd = open(d, O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        (void)fsync(dfd);
        close(dfd);
    }
    free(dir);
}

int atomic_file_commit(AtomicFile *af, DfmError *err) {
    DFM_ASSERT(af && af->f && af->tmp && af->path, "atomic_file_commit needs an AtomicFile opened by atomic_file_open");
    // The first failing step decides the message; later steps still run so the stream is
    // always closed. e == 0 means "no errno to report" (the error flag was set earlier and
    // the flush had nothing left to retry).
    const char *failed = NULL;
    int e = 0;
    int had_error = ferror(af->f);
    if (fflush(af->f) != 0) {
        failed = "write failed";
        e = errno;
    } else if (had_error) {
        failed = "write failed";
    } else if (fsync(fileno(af->f)) != 0) {
        failed = "fsync failed";
        e = errno;
    }
    if (fclose(af->f) != 0 && !failed) {
        failed = "write failed on close";
        e = errno;
    }
    af->f = NULL;
    int rc = 0;
    if (failed) {
        rc = dfm_error_set(err, "%s: %s (%s): is the disk full? The previous file, if any, is unchanged", af->path,
                           failed, e ? strerror(e) : "I/O error");
    } else if (rename(af->tmp, af->path) != 0) {
        e = errno;
        rc = dfm_error_set(err, "%s: cannot rename the temporary file %s into place (%s)", af->path, af->tmp,
                           strerror(e));
    }
    if (rc)
        unlink(af->tmp);
    else if (af->sync_dir)
        sync_parent_dir(af->path);
    free_names(af);
    return rc;
}

void atomic_file_abort(AtomicFile *af) {
    if (!af) return;
    int saved = errno;
    if (af->f) fclose(af->f);
    if (af->tmp) unlink(af->tmp);
    free_names(af);
    errno = saved;
}
