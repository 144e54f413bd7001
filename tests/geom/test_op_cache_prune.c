// Pruning the operator cache: old-format files go, stale temporary files go (young ones stay:
// a concurrent write may own them), current cache files go only when unused longer than asked,
// a cache hit makes a file young again, and nothing dfm did not write is touched (other names,
// look-alike names, subdirectories, symlinks and their targets). A missing directory is an empty
// cache; an unreadable one is an error that names it.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <utime.h>

#include "geom/op_cache.h"
#include "geom/op_cache_prune.h"
#include "geom/shapes.h"

static char g_dir[512];

static void put(const char *name, size_t bytes, long long age_s, long long now) {
    char p[800];
    snprintf(p, sizeof p, "%s/%s", g_dir, name);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    for (size_t i = 0; i < bytes; i++) fputc('x', f);
    fclose(f);
    struct utimbuf t = {.actime = (time_t)(now - age_s), .modtime = (time_t)(now - age_s)};
    assert_int_equal(utime(p, &t), 0);
}

static int exists(const char *name) {
    char p[800];
    snprintf(p, sizeof p, "%s/%s", g_dir, name);
    struct stat sb;
    return lstat(p, &sb) == 0;
}

static int setup(void **state) {
    (void)state;
    const char *t = getenv("TMPDIR");
    snprintf(g_dir, sizeof g_dir, "%s/dfm_test_op_cache_prune_%ld", t && *t ? t : "/tmp", (long)getpid());
    return mkdir(g_dir, 0755);
}

static int teardown(void **state) {
    (void)state;
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

#define KEY_A "0123456789abcdef"
#define KEY_B "fedcba9876543210"
#define KEY_C "00000000000000aa"

static void test_prune_rules(void **state) {
    (void)state;
    long long now = (long long)time(NULL), day = 86400;
    put(KEY_A ".dfmops", 100, 0, now);                               // old format: goes, even when new
    put(KEY_B ".ops.safetensors", 1000, 40 * day, now);              // unused 40 days
    put(KEY_C ".ops.safetensors", 2000, 1 * day, now);               // used yesterday
    put(KEY_A ".ops.safetensors.tmp.Ab12Cd", 30, 2 * 3600, now);     // a killed write, 2 h old
    put(KEY_B ".ops.safetensors.tmp.Zz99Yy", 40, 60, now);           // a write in progress
    put("notes.txt", 7, 400 * day, now);                             // not ours
    put("0123456789ABCDEF.ops.safetensors", 9, 400 * day, now);      // upper-case hex: not a dfm name
    put("0123456789abcde.dfmops", 9, 400 * day, now);                // 15 digits: not a dfm name
    char sub[700], target[700], link[700];
    snprintf(sub, sizeof sub, "%s/" KEY_C ".dfmops", g_dir);         // a directory with a dfm name
    assert_int_equal(mkdir(sub, 0755), 0);
    snprintf(target, sizeof target, "%s/target.bin", g_dir);
    put("target.bin", 5, 400 * day, now);
    snprintf(link, sizeof link, "%s/" KEY_B ".dfmops", g_dir);       // a symlink with a dfm name
    assert_int_equal(symlink(target, link), 0);

    OpCacheConfig cfg;
    op_cache_default_config(&cfg);
    cfg.dir = g_dir;
    OpCachePruneStats st;
    DfmError err = {0};
    // Without an age limit: only the old format and the stale temporary file.
    assert_int_equal(op_cache_prune(&cfg, -1, now, &st, &err), 0);
    assert_int_equal(st.removed_old_format, 1);
    assert_int_equal(st.removed_tmp, 1);
    assert_int_equal(st.removed_unused, 0);
    assert_int_equal(st.bytes_removed, 130);
    assert_int_equal(st.kept, 2);
    assert_int_equal(st.bytes_kept, 3000);
    assert_false(exists(KEY_A ".dfmops"));
    assert_false(exists(KEY_A ".ops.safetensors.tmp.Ab12Cd"));
    assert_true(exists(KEY_B ".ops.safetensors.tmp.Zz99Yy"));
    assert_true(exists(KEY_B ".ops.safetensors"));
    // Unused for more than 30 days: the 40-day file goes, yesterday's stays.
    assert_int_equal(op_cache_prune(&cfg, 30 * day, now, &st, &err), 0);
    assert_int_equal(st.removed_unused, 1);
    assert_int_equal(st.bytes_removed, 1000);
    assert_int_equal(st.kept, 1);
    assert_false(exists(KEY_B ".ops.safetensors"));
    assert_true(exists(KEY_C ".ops.safetensors"));
    // Nothing that dfm does not own was touched.
    assert_true(exists("notes.txt"));
    assert_true(exists("0123456789ABCDEF.ops.safetensors"));
    assert_true(exists("0123456789abcde.dfmops"));
    assert_true(exists(KEY_C ".dfmops"));
    assert_true(exists(KEY_B ".dfmops"));
    assert_true(exists("target.bin"));
    assert_true(exists(KEY_B ".ops.safetensors.tmp.Zz99Yy"));
}

// A hit refreshes the file's time, so it survives an age limit it would otherwise fail.
static void test_hit_makes_young(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&m, 1, 1.0, &err), 0);
    OpCacheConfig cfg;
    op_cache_default_config(&cfg);
    cfg.dir = g_dir;
    Operators ops = {0};
    OpCacheStatus st;
    assert_int_equal(op_cache_load_or_build(&cfg, &m, 8, &ops, &st, &err), 0);
    assert_int_equal(st, OP_CACHE_MISS);
    geom_operators_free(&ops);
    char path[800];
    assert_int_equal(op_cache_path(&cfg, &m, 8, path, sizeof path, &err), 0);
    long long now = (long long)time(NULL);
    struct utimbuf old = {.actime = (time_t)(now - 100 * 86400), .modtime = (time_t)(now - 100 * 86400)};
    assert_int_equal(utime(path, &old), 0);
    assert_int_equal(op_cache_load_or_build(&cfg, &m, 8, &ops, &st, &err), 0);
    assert_int_equal(st, OP_CACHE_HIT);
    geom_operators_free(&ops);
    struct stat sb;
    assert_int_equal(stat(path, &sb), 0);
    assert_true((long long)sb.st_mtime >= now - 5);
    OpCachePruneStats ps;
    assert_int_equal(op_cache_prune(&cfg, 30 * 86400, now, &ps, &err), 0);
    assert_int_equal(ps.removed_unused, 0);
    assert_int_equal(stat(path, &sb), 0);
    // Aged again without a hit, it goes.
    assert_int_equal(utime(path, &old), 0);
    assert_int_equal(op_cache_prune(&cfg, 30 * 86400, now, &ps, &err), 0);
    assert_int_equal(ps.removed_unused, 1);
    assert_int_not_equal(stat(path, &sb), 0);
    mesh_free(&m);
}

static void test_missing_and_unreadable(void **state) {
    (void)state;
    OpCacheConfig cfg;
    op_cache_default_config(&cfg);
    char d[700];
    snprintf(d, sizeof d, "%s/never/made", g_dir);
    cfg.dir = d;
    OpCachePruneStats st;
    DfmError err = {0};
    assert_int_equal(op_cache_prune(&cfg, 0, (long long)time(NULL), &st, &err), 0);
    assert_int_equal(st.kept + st.removed_old_format + st.removed_tmp + st.removed_unused, 0);
    // A file where the directory should be: an error naming it.
    put("plain_file", 3, 0, (long long)time(NULL));
    snprintf(d, sizeof d, "%s/plain_file", g_dir);
    cfg.dir = d;
    assert_int_equal(op_cache_prune(&cfg, 0, (long long)time(NULL), &st, &err), -1);
    assert_non_null(strstr(err.msg, "plain_file"));
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_prune_rules),
        cmocka_unit_test(test_hit_makes_young),
        cmocka_unit_test(test_missing_and_unreadable),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
