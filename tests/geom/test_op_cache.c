// Operator cache: a hit is bit-identical to a fresh build; truncated, bit-flipped,
// wrong-version, wrong-key, wrong-shape and old-format (version 1) files are detected, reported
// and rebuilt; different K or a
// different mesh gets another file; --no-cache touches nothing; the directory comes from
// cfg / DFM_CACHE / XDG_CACHE_HOME; racing processes leave one valid file.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/safetensors.h"
#include "geom/op_cache.h"
#include "geom/shapes.h"
#include "operators_asserts.h"

typedef struct Warnings {
    int n;
    char last[1200];
} Warnings;

static void capture(void *ctx, const char *msg) {
    Warnings *w = ctx;
    w->n++;
    snprintf(w->last, sizeof w->last, "%s", msg);
}

static char g_root[512];

static void make_root(void) {
    const char *t = getenv("TMPDIR");
    snprintf(g_root, sizeof g_root, "%s/dfm_test_op_cache_%ld", t && *t ? t : "/tmp", (long)getpid());
}

static void rm_root(void) {
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_root);
    assert_int_equal(system(cmd), 0);
}

static int count_files(const char *dir) {
    DIR *d = opendir(dir);
    if (!d) return -1;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        if (e->d_name[0] != '.') n++;
    closedir(d);
    return n;
}

typedef struct Fixture {
    Mesh m;
    OpCacheConfig cfg;
    Warnings w;
    char dir[600];
    char path[800];
    Operators fresh;  // built without the cache
} Fixture;

static int setup(void **state) {
    Fixture *fx = calloc(1, sizeof *fx);
    DfmError err = {0};
    if (shapes_icosphere(&fx->m, 2, 1.0, &err)) return -1;
    snprintf(fx->dir, sizeof fx->dir, "%s/nested/cache", g_root);  // created on demand
    op_cache_default_config(&fx->cfg);
    fx->cfg.dir = fx->dir;
    fx->cfg.warn = capture;
    fx->cfg.warn_ctx = &fx->w;
    if (op_cache_path(&fx->cfg, &fx->m, 12, fx->path, sizeof fx->path, &err)) return -1;
    if (geom_operators_build(&fx->m, 12, &fx->fresh, &err)) return -1;
    *state = fx;
    return 0;
}

static int teardown(void **state) {
    Fixture *fx = *state;
    geom_operators_free(&fx->fresh);
    mesh_free(&fx->m);
    free(fx);
    rm_root();
    return 0;
}

static void load(Fixture *fx, int k, OpCacheStatus want) {
    Operators o;
    OpCacheStatus st;
    DfmError err = {0};
    assert_int_equal(op_cache_load_or_build(&fx->cfg, &fx->m, k, &o, &st, &err), 0);
    assert_int_equal(st, want);
    if (k == 12) assert_same_operators(&o, &fx->fresh);
    geom_operators_free(&o);
}

static void test_hit_identical(void **state) {
    Fixture *fx = *state;
    load(fx, 12, OP_CACHE_MISS);
    struct stat st;
    assert_int_equal(stat(fx->path, &st), 0);
    load(fx, 12, OP_CACHE_HIT);
    load(fx, 12, OP_CACHE_HIT);
    assert_int_equal(fx->w.n, 0);
    assert_int_equal(count_files(fx->dir), 1);  // no temporary files left behind
}

static void rewrite(const char *path, long keep, long flip_at) {
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc(n);
    assert_int_equal(fread(b, 1, n, f), n);
    fclose(f);
    if (flip_at >= 0) b[flip_at < 0 ? 0 : (flip_at < n ? flip_at : n - 1)] ^= 0x10;
    f = fopen(path, "wb");
    fwrite(b, 1, keep >= 0 ? keep : n, f);
    fclose(f);
    free(b);
}

static long file_size(const char *path) {
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    return (long)st.st_size;
}

static void expect_rebuild(Fixture *fx, const char *why) {
    int n0 = fx->w.n;
    load(fx, 12, OP_CACHE_REBUILT);
    assert_int_equal(fx->w.n, n0 + 1);
    if (!strstr(fx->w.last, why)) fail_msg("warning '%s' does not mention '%s'", fx->w.last, why);
    assert_non_null(strstr(fx->w.last, fx->path));
    load(fx, 12, OP_CACHE_HIT);  // the rewritten file is good again
}

// Rewrites the cache file at path with metadata `key` set to `value` (a valid file otherwise,
// with a matching checksum).
static void rewrite_meta(const char *path, const char *key, const char *value) {
    StFile f;
    DfmError err = {0};
    assert_int_equal(st_read(&f, path, &err), 0);
    StWriter w;
    st_writer_init(&w);
    for (int i = 0; i < f.n_tensors; i++) {
        const StTensor *t = &f.tensors[i];
        st_writer_add(&w, t->name, t->dtype, t->ndim, t->shape, st_tensor_data(&f, t));
    }
    for (int i = 0; i < f.n_meta; i++)
        if (strcmp(f.meta[i].key, ST_CHECKSUM_KEY))
            st_writer_meta(&w, f.meta[i].key, strcmp(f.meta[i].key, key) ? f.meta[i].value : value);
    assert_int_equal(st_writer_write(&w, path, &err), 0);
    st_writer_free(&w);
    st_free(&f);
}

static void test_corruption_detected(void **state) {
    Fixture *fx = *state;
    load(fx, 12, OP_CACHE_MISS);
    long n = file_size(fx->path);
    rewrite(fx->path, n - 1, -1);  // truncated by one byte
    expect_rebuild(fx, "truncated");
    rewrite(fx->path, 100, -1);  // truncated inside the header
    expect_rebuild(fx, "truncated");
    rewrite(fx->path, 0, -1);  // empty
    expect_rebuild(fx, "truncated");
    rewrite(fx->path, -1, n / 2);  // one bit in the eigenvectors
    expect_rebuild(fx, "checksum mismatch");
    rewrite(fx->path, -1, n - 1);  // the last byte (gradY)
    expect_rebuild(fx, "checksum mismatch");
    rewrite(fx->path, -1, 2000);  // the area / mass
    expect_rebuild(fx, "checksum mismatch");
    rewrite(fx->path, -1, 3);  // the header length
    expect_rebuild(fx, "header length");
    // Valid safetensors files that are not this request's cache file (checksums matching).
    rewrite_meta(fx->path, "format_version", "3");
    expect_rebuild(fx, "format version 3, this dfm reads version 2");
    rewrite_meta(fx->path, "format", "dfm checkpoint");
    expect_rebuild(fx, "not a dfm operator cache file");
    rewrite_meta(fx->path, "nv", "41");
    expect_rebuild(fx, "holds V=41");
    // The format of version 1 (binary header "DFMOPS\r\n") under the new name: refused, not misread.
    FILE *f = fopen(fx->path, "wb");
    fwrite("DFMOPS\r\n\1\0\0\0\x80\0\0\0", 1, 16, f);
    for (long i = 16; i < n; i++) fputc(0, f);
    fclose(f);
    expect_rebuild(fx, "old format (version 1");
    // Garbage of the right size.
    f = fopen(fx->path, "wb");
    for (long i = 0; i < n; i++) fputc((int)(i * 7 & 0xff), f);
    fclose(f);
    expect_rebuild(fx, "header length");
}

// A tensor of the wrong shape or a malformed CSR array in a file whose checksum matches.
static void test_bad_tensors(void **state) {
    Fixture *fx = *state;
    load(fx, 12, OP_CACHE_MISS);
    StFile f;
    DfmError err = {0};
    for (int c = 0; c < 3; c++) {
        assert_int_equal(st_read(&f, fx->path, &err), 0);
        StWriter w;
        st_writer_init(&w);
        int *rowptr = NULL;
        for (int i = 0; i < f.n_tensors; i++) {
            const StTensor *t = &f.tensors[i];
            int64_t shape[ST_MAX_DIMS];
            memcpy(shape, t->shape, sizeof shape);
            const void *data = st_tensor_data(&f, t);
            if (c == 0 && !strcmp(t->name, "evals")) shape[0]--;  // K - 1 eigenvalues
            if (c == 1 && !strcmp(t->name, "gradX.rowptr")) {      // rows out of order
                rowptr = malloc(t->end - t->begin);
                memcpy(rowptr, data, t->end - t->begin);
                rowptr[5] = rowptr[6] + 1;
                data = rowptr;
            }
            if (c == 2 && !strcmp(t->name, "frames")) continue;  // missing
            st_writer_add(&w, t->name, t->dtype, t->ndim, shape, data);
        }
        for (int i = 0; i < f.n_meta; i++)
            if (strcmp(f.meta[i].key, ST_CHECKSUM_KEY)) st_writer_meta(&w, f.meta[i].key, f.meta[i].value);
        assert_int_equal(st_writer_write(&w, fx->path, &err), 0);
        st_writer_free(&w);
        st_free(&f);
        free(rowptr);
        const char *why[3] = {"tensor evals is F64 with 1 dims (11", "malformed sparse matrix arrays", "14"};
        expect_rebuild(fx, why[c]);
    }
}

static void test_key_and_k(void **state) {
    Fixture *fx = *state;
    load(fx, 12, OP_CACHE_MISS);
    // Another K: another file, built.
    char path13[800];
    DfmError err = {0};
    assert_int_equal(op_cache_path(&fx->cfg, &fx->m, 13, path13, sizeof path13, &err), 0);
    assert_string_not_equal(path13, fx->path);
    load(fx, 13, OP_CACHE_MISS);
    load(fx, 13, OP_CACHE_HIT);
    assert_int_equal(count_files(fx->dir), 2);
    // The K = 12 file under the K = 13 name: a valid file for the wrong request.
    char cmd[2000];
    snprintf(cmd, sizeof cmd, "cp '%s' '%s'", fx->path, path13);
    assert_int_equal(system(cmd), 0);
    int n0 = fx->w.n;
    load(fx, 13, OP_CACHE_REBUILT);
    assert_int_equal(fx->w.n, n0 + 1);
    assert_non_null(strstr(fx->w.last, "key"));
    // The key depends on every vertex bit, the faces and the flags.
    uint64_t k0 = op_cache_key(&fx->m, 12, 1);
    assert_true(op_cache_key(&fx->m, 12, 0) != k0);
    assert_true(op_cache_key(&fx->m, 13, 1) != k0);
    fx->m.verts[100] = nextafter(fx->m.verts[100], 2.0);
    assert_true(op_cache_key(&fx->m, 12, 1) != k0);
    fx->m.verts[100] = nextafter(fx->m.verts[100], -2.0);
    assert_true(op_cache_key(&fx->m, 12, 1) == k0);
    int t = fx->m.faces[0];
    fx->m.faces[0] = fx->m.faces[1];
    fx->m.faces[1] = t;
    assert_true(op_cache_key(&fx->m, 12, 1) != k0);
    fx->m.faces[1] = fx->m.faces[0];
    fx->m.faces[0] = t;
}

static void test_disabled_and_dirs(void **state) {
    Fixture *fx = *state;
    fx->cfg.enabled = 0;
    load(fx, 12, OP_CACHE_DISABLED);
    assert_int_equal(count_files(fx->dir), -1);  // not even created
    fx->cfg.enabled = 1;
    // Directory resolution order.
    char buf[1024];
    DfmError err = {0};
    OpCacheConfig c;
    op_cache_default_config(&c);
    setenv("DFM_CACHE", "/x/dfm-cache", 1);
    assert_int_equal(op_cache_dir(&c, buf, sizeof buf, &err), 0);
    assert_string_equal(buf, "/x/dfm-cache");
    c.dir = "/explicit";
    assert_int_equal(op_cache_dir(&c, buf, sizeof buf, &err), 0);
    assert_string_equal(buf, "/explicit");
    c.dir = NULL;
    unsetenv("DFM_CACHE");
    setenv("XDG_CACHE_HOME", "/xdg", 1);
    assert_int_equal(op_cache_dir(&c, buf, sizeof buf, &err), 0);
    assert_string_equal(buf, "/xdg/dfm");
    unsetenv("XDG_CACHE_HOME");
    const char *home = getenv("HOME");
    char *saved = home ? strdup(home) : NULL;
    setenv("HOME", "/home/someone", 1);
    assert_int_equal(op_cache_dir(&c, buf, sizeof buf, &err), 0);
    assert_string_equal(buf, "/home/someone/.cache/dfm");
    unsetenv("HOME");
    assert_int_equal(op_cache_dir(&c, buf, sizeof buf, &err), -1);
    assert_non_null(strstr(err.msg, "--no-cache"));
    if (saved) setenv("HOME", saved, 1);
    free(saved);
    // An unusable directory (a regular file): warning, operators still returned.
    char file[700];
    snprintf(file, sizeof file, "%s/plainfile", g_root);
    mkdir(g_root, 0755);
    FILE *f = fopen(file, "w");
    fputs("x", f);
    fclose(f);
    fx->cfg.dir = file;
    int n0 = fx->w.n;
    load(fx, 12, OP_CACHE_NOT_STORED);  // not "built, cached"
    assert_int_equal(fx->w.n, n0 + 1);
    assert_non_null(strstr(fx->w.last, "not cached"));
    fx->cfg.dir = fx->dir;
    // A directory where the cache file belongs: named as such (not "truncated (4096 bytes)"),
    // operators built, status "not stored", twice in a row (nothing changes on disk).
    assert_int_equal(mkdir(g_root, 0755) == 0 || errno == EEXIST, 1);
    char nested[700];
    snprintf(nested, sizeof nested, "%s/nested", g_root);
    mkdir(nested, 0755);
    mkdir(fx->dir, 0755);
    assert_int_equal(mkdir(fx->path, 0755), 0);
    for (int rep = 0; rep < 2; rep++) {
        n0 = fx->w.n;
        load(fx, 12, OP_CACHE_NOT_STORED);
        assert_int_equal(fx->w.n, n0 + 1);
        assert_non_null(strstr(fx->w.last, "is a directory, not a cache file"));
        assert_null(strstr(fx->w.last, "truncated"));
    }
    // A FIFO there: refused without blocking (the read never opens it).
    assert_int_equal(rmdir(fx->path), 0);
    assert_int_equal(mkfifo(fx->path, 0644), 0);
    n0 = fx->w.n;
    load(fx, 12, OP_CACHE_NOT_STORED);
    assert_non_null(strstr(fx->w.last, "is a FIFO, not a cache file"));
    assert_int_equal(unlink(fx->path), 0);
    // op_cache_read_file itself refuses a FIFO at once as well.
    assert_int_equal(mkfifo(fx->path, 0644), 0);
    Operators o;
    DfmError err2 = {0};
    assert_int_equal(op_cache_read_file(fx->path, 1, fx->m.nv, fx->m.nf, 12, &o, &err2), -1);
    assert_non_null(strstr(err2.msg, "FIFO"));
    assert_int_equal(unlink(fx->path), 0);
}

// Child mode for the race test (exec'd fresh: OpenMP/OpenBLAS thread pools do not survive
// fork): load or build into dir, compare with a fresh build, exit 0 when identical and quiet.
static int race_child(const char *dir) {
    Mesh m = {0};
    DfmError err = {0};
    if (shapes_icosphere(&m, 2, 1.0, &err)) return 2;
    Warnings w = {0};
    OpCacheConfig cfg;
    op_cache_default_config(&cfg);
    cfg.dir = dir;
    cfg.warn = capture;
    cfg.warn_ctx = &w;
    Operators o, fresh;
    OpCacheStatus st;
    if (op_cache_load_or_build(&cfg, &m, 12, &o, &st, &err)) return 3;
    if (geom_operators_build(&m, 12, &fresh, &err)) return 4;
    int same = !memcmp(o.evecs, fresh.evecs, sizeof(double) * o.nv * o.k) &&
               !memcmp(o.gradX.val, fresh.gradX.val, sizeof(double) * o.gradX.nnz);
    geom_operators_free(&o);
    geom_operators_free(&fresh);
    mesh_free(&m);
    return same && w.n == 0 ? 0 : 1;
}

// Several processes building the same mesh into an empty cache at once.
static void test_race(void **state) {
    Fixture *fx = *state;
    enum { NP = 4 };
    pid_t pids[NP];
    char self[1024];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    assert_true(n > 0);
    self[n] = 0;
    for (int i = 0; i < NP; i++) {
        pids[i] = fork();
        assert_true(pids[i] >= 0);
        if (pids[i] == 0) {
            execl(self, self, "--race-child", fx->dir, (char *)NULL);
            _exit(127);
        }
    }
    for (int i = 0; i < NP; i++) {
        int status;
        assert_int_equal(waitpid(pids[i], &status, 0), pids[i]);
        assert_true(WIFEXITED(status));
        assert_int_equal(WEXITSTATUS(status), 0);
    }
    assert_int_equal(count_files(fx->dir), 1);
    load(fx, 12, OP_CACHE_HIT);
}

int main(int argc, char **argv) {
    if (argc == 3 && !strcmp(argv[1], "--race-child")) return race_child(argv[2]);
    make_root();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_hit_identical, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corruption_detected, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_tensors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_key_and_k, setup, teardown),
        cmocka_unit_test_setup_teardown(test_disabled_and_dirs, setup, teardown),
        cmocka_unit_test_setup_teardown(test_race, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
