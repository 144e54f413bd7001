// The operator cache: directory, key, load or build and store (the file format itself is in
// op_cache_file.c).
#include "geom/op_cache.h"

#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/hash.h"
#include "geom/op_cache_prune.h"
#include "geom/grad_ops.h"

// Eigen tolerance used by geom_operators_build (geom_eigs with tol 0 → 1e-10), in the key so
// a change of it invalidates old files.
#define EIG_TOL_IN_KEY 1e-10

// The version of the key's recipe (not of the file format: the key also names an eigenbasis
// in functional-map files, which a new container must not invalidate).
#define OP_CACHE_KEY_VERSION 1u

#define OP_CACHE_FILE_SUFFIX ".ops.safetensors"

void op_cache_default_config(OpCacheConfig *cfg) {
    memset(cfg, 0, sizeof *cfg);
    cfg->enabled = 1;
    cfg->normalized = 1;
}

static void warn(const OpCacheConfig *cfg, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void warn(const OpCacheConfig *cfg, const char *fmt, ...) {
    char msg[1200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (cfg && cfg->warn) cfg->warn(cfg->warn_ctx, msg);
    else fprintf(stderr, "dfm: warning: %s\n", msg);
}

int op_cache_dir(const OpCacheConfig *cfg, char *buf, size_t n, DfmError *err) {
    const char *d = cfg ? cfg->dir : NULL;
    int w;
    if (d && *d) w = snprintf(buf, n, "%s", d);
    else if ((d = getenv("DFM_CACHE")) && *d) w = snprintf(buf, n, "%s", d);
    else if ((d = getenv("XDG_CACHE_HOME")) && *d) w = snprintf(buf, n, "%s/dfm", d);
    else if ((d = getenv("HOME")) && *d) w = snprintf(buf, n, "%s/.cache/dfm", d);
    else
        return dfm_error_set(err, "operator cache: no directory (set --cache DIR, DFM_CACHE or HOME, or use --no-cache)");
    if (w < 0 || (size_t)w >= n) return dfm_error_set(err, "operator cache: directory path too long");
    return 0;
}

uint64_t op_cache_key(const Mesh *m, int k, int normalized) {
    DfmHasher h;
    dfm_hasher_init(&h, 0x64666d6f70736b31ull);
    static const char tag[] = "dfm operators";
    dfm_hasher_update(&h, tag, sizeof tag);
    dfm_hasher_u64(&h, OP_CACHE_KEY_VERSION);
    dfm_hasher_u64(&h, (uint64_t)m->nv);
    dfm_hasher_u64(&h, (uint64_t)m->nf);
    dfm_hasher_update(&h, m->verts, sizeof(double) * 3 * (size_t)m->nv);
    dfm_hasher_update(&h, m->faces, sizeof(int) * 3 * (size_t)m->nf);
    dfm_hasher_u64(&h, (uint64_t)k);
    dfm_hasher_u64(&h, (uint64_t)(normalized != 0));
    double params[2] = {EIG_TOL_IN_KEY, GEOM_GRAD_EPS};
    dfm_hasher_update(&h, params, sizeof params);
    return dfm_hasher_final(&h);
}

int op_cache_path(const OpCacheConfig *cfg, const Mesh *m, int k, char *buf, size_t n, DfmError *err) {
    char dir[4096];
    if (op_cache_dir(cfg, dir, sizeof dir, err)) return -1;
    int w = snprintf(buf, n, "%s/%016" PRIx64 OP_CACHE_FILE_SUFFIX, dir, op_cache_key(m, k, cfg ? cfg->normalized : 1));
    if (w < 0 || (size_t)w >= n) return dfm_error_set(err, "operator cache: path too long");
    return 0;
}

// mkdir -p; returns 0 or -1 (errno set).
static int make_dirs(const char *dir) {
    char buf[4096];
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof buf) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(buf, dir, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == 0) {
            char c = buf[i];
            buf[i] = 0;
            if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
            buf[i] = c;
        }
    }
    struct stat st;
    if (stat(dir, &st) != 0) return -1;
    if (!S_ISDIR(st.st_mode)) {
        errno = ENOTDIR;
        return -1;
    }
    return 0;
}

int op_cache_load_or_build(const OpCacheConfig *cfg_in, const Mesh *m, int k, Operators *out, OpCacheStatus *status,
                           DfmError *err) {
    OpCacheConfig defcfg;
    if (!cfg_in) op_cache_default_config(&defcfg);
    const OpCacheConfig *cfg = cfg_in ? cfg_in : &defcfg;
    if (status) *status = OP_CACHE_DISABLED;
    if (!cfg->enabled) return geom_operators_build(m, k, out, err);

    char dir[4096], path[4200];
    DfmError cerr = {0};
    if (op_cache_dir(cfg, dir, sizeof dir, &cerr)) {
        warn(cfg, "%s; building without the cache", cerr.msg);
        return geom_operators_build(m, k, out, err);
    }
    uint64_t key = op_cache_key(m, k, cfg->normalized);
    snprintf(path, sizeof path, "%s/%016" PRIx64 OP_CACHE_FILE_SUFFIX, dir, key);
    OpCacheStatus st = OP_CACHE_MISS;
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
        // Neither readable nor replaceable (a rename cannot put a file over a directory).
        if (geom_operators_build(m, k, out, err)) return -1;
        if (status) *status = OP_CACHE_NOT_STORED;
        warn(cfg, "operator cache: %s is %s, not a cache file; remove it (operators built, not cached)", path,
             S_ISDIR(sb.st_mode) ? "a directory" : S_ISFIFO(sb.st_mode) ? "a FIFO" : "a special file");
        return 0;
    }
    if (access(path, F_OK) == 0) {
        if (op_cache_read_file(path, key, m->nv, m->nf, k, out, &cerr) == 0) {
            if (status) *status = OP_CACHE_HIT;
            op_cache_touch(path);  // the age op_cache_prune goes by: time since last use
            return 0;
        }
        warn(cfg, "ignoring operator cache file: %s; rebuilding it", cerr.msg);
        dfm_error_clear(&cerr);
        st = OP_CACHE_REBUILT;
    }
    if (geom_operators_build(m, k, out, err)) return -1;
    if (status) *status = st;
    if (make_dirs(dir) != 0) {
        warn(cfg, "cannot create the operator cache directory '%s': %s (not cached)", dir, strerror(errno));
        if (status) *status = OP_CACHE_NOT_STORED;
        return 0;
    }
    if (op_cache_write_file(path, key, m->nf, cfg->normalized, out, &cerr)) {
        warn(cfg, "could not write the operator cache: %s (not cached)", cerr.msg);
        if (status) *status = OP_CACHE_NOT_STORED;
    }
    return 0;
}
