// Pruning the operator cache: see op_cache_prune.h.
#include "geom/op_cache_prune.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static bool is_hex16(const char *s) {
    for (int i = 0; i < 16; i++)
        if (!((s[i] >= '0' && s[i] <= '9') || (s[i] >= 'a' && s[i] <= 'f'))) return false;
    return true;
}

// "<16 hex><suffix>" exactly.
static bool is_key_file(const char *name, const char *suffix) {
    size_t n = strlen(name), ns = strlen(suffix);
    return n == 16 + ns && is_hex16(name) && !strcmp(name + 16, suffix);
}

// "<16 hex><suffix>.tmp.XXXXXX", the temporary name atomic_file gives a cache file (mkstemp's
// 6 characters).
static bool is_tmp_file(const char *name, const char *suffix) {
    size_t n = strlen(name), ns = strlen(suffix);
    return n == 16 + ns + 11 && is_hex16(name) && !strncmp(name + 16, suffix, ns) && !strncmp(name + 16 + ns, ".tmp.", 5);
}

typedef enum { KEEP, REMOVE_OLD_FORMAT, REMOVE_TMP, REMOVE_UNUSED, NOT_OURS } Verdict;

static Verdict judge(const char *name, const struct stat *sb, long long older_than_s, long long now_s) {
    long long age = now_s - (long long)sb->st_mtime;
    if (is_key_file(name, ".dfmops")) return REMOVE_OLD_FORMAT;
    if (is_key_file(name, ".ops.safetensors")) return older_than_s >= 0 && age > older_than_s ? REMOVE_UNUSED : KEEP;
    if (is_tmp_file(name, ".ops.safetensors") || is_tmp_file(name, ".dfmops"))
        return age > OP_CACHE_PRUNE_TMP_AGE_S ? REMOVE_TMP : NOT_OURS;  // young: maybe a write in progress
    return NOT_OURS;
}

int op_cache_prune(const OpCacheConfig *cfg, long long older_than_s, long long now_s, OpCachePruneStats *stats,
                   DfmError *err) {
    memset(stats, 0, sizeof *stats);
    char dir[4096];
    if (op_cache_dir(cfg, dir, sizeof dir, err)) return -1;
    DIR *d = opendir(dir);
    if (!d) {
        if (errno == ENOENT) return 0;
        return dfm_error_set(err, "operator cache '%s': cannot read the directory: %s", dir, strerror(errno));
    }
    int rc = 0;
    struct dirent *e;
    while (!rc && (e = readdir(d))) {
        char path[8192];
        if (snprintf(path, sizeof path, "%s/%s", dir, e->d_name) >= (int)sizeof path) continue;
        struct stat sb;
        if (lstat(path, &sb) || !S_ISREG(sb.st_mode)) continue;  // gone meanwhile, or not a plain file
        Verdict v = judge(e->d_name, &sb, older_than_s, now_s);
        if (v == NOT_OURS) continue;
        if (v == KEEP) {
            stats->kept++;
            stats->bytes_kept += (long long)sb.st_size;
            continue;
        }
        if (unlink(path) && errno != ENOENT) {
            rc = dfm_error_set(err, "operator cache: cannot remove '%s': %s", path, strerror(errno));
            break;
        }
        stats->bytes_removed += (long long)sb.st_size;
        if (v == REMOVE_OLD_FORMAT) stats->removed_old_format++;
        else if (v == REMOVE_TMP) stats->removed_tmp++;
        else stats->removed_unused++;
    }
    closedir(d);
    return rc;
}

void op_cache_touch(const char *path) {
    (void)utimensat(AT_FDCWD, path, NULL, 0);
}
