// Atomic file replacement (core/atomic_file.h): a commit writes the content with mode 0644;
// an abort or any failure (missing directory, a write error, a rename that cannot succeed)
// leaves an existing file unchanged and no temporary file behind; errors name the path;
// two writers of one path get distinct temporary files.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/atomic_file.h"

typedef struct Fixture {
    char dir[512];
    char path[600];  // dir/out.txt
} Fixture;

static int setup(void **state) {
    Fixture *fx = calloc(1, sizeof *fx);
    if (!fx) return -1;
    const char *t = getenv("TMPDIR");
    snprintf(fx->dir, sizeof fx->dir, "%s/dfm_test_atomic_XXXXXX", t && *t ? t : "/tmp");
    if (!mkdtemp(fx->dir)) {
        free(fx);
        return -1;
    }
    snprintf(fx->path, sizeof fx->path, "%s/out.txt", fx->dir);
    *state = fx;
    return 0;
}

// Removes the fixture directory and everything left in it (one level: the tests make no
// deeper trees except the empty "target is a directory" case).
static int teardown(void **state) {
    Fixture *fx = *state;
    DIR *d = opendir(fx->dir);
    if (d) {
        struct dirent *e;
        char p[1200];
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            snprintf(p, sizeof p, "%s/%s", fx->dir, e->d_name);
            if (remove(p) != 0) rmdir(p);
        }
        closedir(d);
    }
    rmdir(fx->dir);
    free(fx);
    return 0;
}

// Number of directory entries (besides . and ..), and how many contain ".tmp".
static int count_entries(const char *dir, int *n_tmp) {
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    *n_tmp = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        n++;
        if (strstr(e->d_name, ".tmp")) (*n_tmp)++;
    }
    closedir(d);
    return n;
}

static void write_plain(const char *path, const char *text) {
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    assert_int_equal(fputs(text, f) >= 0, 1);
    assert_int_equal(fclose(f), 0);
}

static void assert_content(const char *path, const char *want) {
    char buf[256] = {0};
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    assert_string_equal(buf, want);
}

static void test_commit_writes_content(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    AtomicFile af;
    assert_int_equal(atomic_file_open(&af, fx->path, "w", &err), 0);
    assert_non_null(af.f);
    // The temporary file is beside the target and named after it.
    assert_non_null(af.tmp);
    assert_memory_equal(af.tmp, fx->path, strlen(fx->path));
    assert_non_null(strstr(af.tmp + strlen(fx->path), ".tmp."));
    assert_int_not_equal(access(fx->path, F_OK), 0);  // nothing at path before the commit
    fprintf(af.f, "hello %d\n", 42);
    assert_int_equal(atomic_file_commit(&af, &err), 0);
    assert_false(err.failed);
    assert_null(af.f);
    assert_null(af.tmp);
    assert_null(af.path);
    assert_content(fx->path, "hello 42\n");
    struct stat st;
    assert_int_equal(stat(fx->path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0644);
    int n_tmp;
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);

    // A second commit replaces the file; with sync_dir the directory is synced too.
    assert_int_equal(atomic_file_open(&af, fx->path, "wb", &err), 0);
    af.sync_dir = true;
    fputs("second", af.f);
    assert_int_equal(atomic_file_commit(&af, &err), 0);
    assert_content(fx->path, "second");
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);
    atomic_file_abort(&af);  // after a commit: does nothing
    assert_content(fx->path, "second");
}

// A path without a directory part: the temporary file goes to the current directory.
static void test_relative_path(void **state) {
    Fixture *fx = *state;
    char cwd[1024];
    assert_non_null(getcwd(cwd, sizeof cwd));
    assert_int_equal(chdir(fx->dir), 0);
    DfmError err = {0};
    AtomicFile af;
    int rc = atomic_file_open(&af, "rel.txt", "w", &err);
    if (rc == 0) {
        af.sync_dir = true;
        fputs("rel", af.f);
        rc = atomic_file_commit(&af, &err);
    }
    assert_int_equal(chdir(cwd), 0);
    assert_int_equal(rc, 0);
    char p[700];
    snprintf(p, sizeof p, "%s/rel.txt", fx->dir);
    assert_content(p, "rel");
}

static void test_abort_leaves_existing_file(void **state) {
    Fixture *fx = *state;
    write_plain(fx->path, "old content\n");
    DfmError err = {0};
    AtomicFile af;
    assert_int_equal(atomic_file_open(&af, fx->path, "w", &err), 0);
    fputs("new content that must not appear\n", af.f);
    fflush(af.f);
    int n_tmp;
    assert_int_equal(count_entries(fx->dir, &n_tmp), 2);  // the target and the temporary file
    assert_int_equal(n_tmp, 1);
    errno = EIO;
    atomic_file_abort(&af);
    assert_int_equal(errno, EIO);  // preserved for the caller's message
    assert_null(af.f);
    assert_null(af.tmp);
    assert_content(fx->path, "old content\n");
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);
    // Safe on a zeroed struct and twice in a row.
    AtomicFile zero = {0};
    atomic_file_abort(&zero);
    atomic_file_abort(&af);
    assert_false(err.failed);
}

static void test_open_missing_directory(void **state) {
    (void)state;
    const char *path = "/nonexistent-dir-dfm-atomic/sub/x.bin";
    DfmError err = {0};
    AtomicFile af;
    memset(&af, 0x5a, sizeof af);  // garbage in: zeroed out on failure
    assert_int_equal(atomic_file_open(&af, path, "wb", &err), -1);
    assert_true(err.failed);
    assert_non_null(strstr(err.msg, path));
    assert_non_null(strstr(err.msg, "cannot create"));
    assert_non_null(strstr(err.msg, "directory exists"));
    assert_null(af.f);
    assert_null(af.tmp);
    assert_null(af.path);
    atomic_file_abort(&af);  // safe after a failed open

    dfm_error_clear(&err);
    assert_int_equal(atomic_file_open(&af, "", "w", &err), -1);
    assert_true(err.failed);
}

// The target is an existing directory: the rename fails (EISDIR); the error names the path,
// the directory is untouched and no temporary file is left.
static void test_commit_rename_fails(void **state) {
    Fixture *fx = *state;
    char target[700];
    snprintf(target, sizeof target, "%s/target", fx->dir);
    assert_int_equal(mkdir(target, 0755), 0);
    DfmError err = {0};
    AtomicFile af;
    assert_int_equal(atomic_file_open(&af, target, "w", &err), 0);
    fputs("content", af.f);
    int n_tmp;
    assert_int_equal(count_entries(fx->dir, &n_tmp), 2);
    assert_int_equal(n_tmp, 1);
    assert_int_equal(atomic_file_commit(&af, &err), -1);
    assert_true(err.failed);
    assert_non_null(strstr(err.msg, target));
    assert_non_null(strstr(err.msg, "rename"));
    assert_null(af.f);
    assert_null(af.tmp);
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);
    struct stat st;
    assert_int_equal(stat(target, &st), 0);
    assert_true(S_ISDIR(st.st_mode));
}

// A stream whose error flag is set (here: reading from a write-only stream, which glibc
// flags as an error) must not be renamed into place.
static void test_commit_after_stream_error(void **state) {
    Fixture *fx = *state;
    write_plain(fx->path, "old\n");
    DfmError err = {0};
    AtomicFile af;
    assert_int_equal(atomic_file_open(&af, fx->path, "w", &err), 0);
    fputs("half written", af.f);
    assert_int_equal(fgetc(af.f), EOF);
    assert_true(ferror(af.f));
    assert_int_equal(atomic_file_commit(&af, &err), -1);
    assert_non_null(strstr(err.msg, fx->path));
    assert_non_null(strstr(err.msg, "write failed"));
    assert_content(fx->path, "old\n");
    int n_tmp;
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);
}

// Two writers of one path (as concurrent runs sharing the operator cache): distinct
// temporary files, the last commit wins with its complete content.
static void test_two_writers(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    AtomicFile a, b;
    assert_int_equal(atomic_file_open(&a, fx->path, "w", &err), 0);
    assert_int_equal(atomic_file_open(&b, fx->path, "w", &err), 0);
    assert_string_not_equal(a.tmp, b.tmp);
    fputs("from a", a.f);
    fputs("from b", b.f);
    assert_int_equal(atomic_file_commit(&b, &err), 0);
    assert_content(fx->path, "from b");
    assert_int_equal(atomic_file_commit(&a, &err), 0);
    assert_content(fx->path, "from a");
    int n_tmp;
    assert_int_equal(count_entries(fx->dir, &n_tmp), 1);
    assert_int_equal(n_tmp, 0);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_commit_writes_content, setup, teardown),
        cmocka_unit_test_setup_teardown(test_relative_path, setup, teardown),
        cmocka_unit_test_setup_teardown(test_abort_leaves_existing_file, setup, teardown),
        cmocka_unit_test(test_open_missing_directory),
        cmocka_unit_test_setup_teardown(test_commit_rename_fails, setup, teardown),
        cmocka_unit_test_setup_teardown(test_commit_after_stream_error, setup, teardown),
        cmocka_unit_test_setup_teardown(test_two_writers, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
