// The dataset-directory rule (train/data_dir.h): an existing directory is used as it is; a
// missing one is looked up by its last component in $DFM_DATA, else in ../shared/data; when
// that is missing too the name is kept (and opening it fails with the rule in the message).
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "train/data_dir.h"
#include "train/dataset.h"

static char g_root[256], g_cwd[4096];

static int setup(void **state) {
    (void)state;
    if (!getcwd(g_cwd, sizeof g_cwd)) return -1;
    snprintf(g_root, sizeof g_root, "/tmp/dfm_data_dir_%d", (int)getpid());
    char p[512];
    const char *dirs[] = {"", "/elsewhere", "/elsewhere/FAUST_r", "/repo", "/shared", "/shared/data",
                          "/shared/data/SMAL_r", "/repo/local"};
    for (size_t i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        snprintf(p, sizeof p, "%s%s", g_root, dirs[i]);
        if (mkdir(p, 0755)) return -1;
    }
    snprintf(p, sizeof p, "%s/repo", g_root);
    return chdir(p);
}

static int teardown(void **state) {
    (void)state;
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_root);
    int rc = chdir(g_cwd);
    return system(cmd) || rc;
}

static void test_rule(void **state) {
    (void)state;
    char out[4096], want[4096];
    DfmError err = {0};
    // DFM_DATA set: a missing dir by its last component, with or without a trailing slash.
    snprintf(want, sizeof want, "%s/elsewhere", g_root);
    assert_int_equal(setenv("DFM_DATA", want, 1), 0);
    snprintf(want, sizeof want, "%s/elsewhere/FAUST_r", g_root);
    const char *missing[] = {"../shared/data/FAUST_r", "/work/nowhere/FAUST_r/", "FAUST_r"};
    for (int i = 0; i < 3; i++) {
        assert_int_equal(data_dir_resolve(out, sizeof out, missing[i], &err), 1);
        assert_string_equal(out, want);
    }
    // An existing directory wins over DFM_DATA.
    assert_int_equal(data_dir_resolve(out, sizeof out, "local", &err), 0);
    assert_string_equal(out, "local");
    // Missing in both places: the name is kept.
    assert_int_equal(data_dir_resolve(out, sizeof out, "../shared/data/SCAPE_r", &err), 0);
    assert_string_equal(out, "../shared/data/SCAPE_r");
    // Nothing to look up.
    assert_int_equal(data_dir_resolve(out, sizeof out, "/nowhere/..", &err), 0);
    assert_int_equal(data_dir_resolve(out, sizeof out, "", &err), 0);
    // DFM_DATA unset or empty: ../shared/data (from the current directory).
    const char *env[] = {NULL, ""};
    for (int i = 0; i < 2; i++) {
        if (env[i]) assert_int_equal(setenv("DFM_DATA", env[i], 1), 0);
        else assert_int_equal(unsetenv("DFM_DATA"), 0);
        assert_int_equal(data_dir_resolve(out, sizeof out, "/nowhere/shared/data/SMAL_r", &err), 1);
        assert_string_equal(out, "../shared/data/SMAL_r");
        assert_int_equal(data_dir_resolve(out, sizeof out, "FAUST_r", &err), 0);
        assert_string_equal(out, "FAUST_r");
    }
    // Too long for the output: an error, not a cut path.
    assert_int_equal(data_dir_resolve(out, 8, "../shared/data/SMAL_r", &err), -1);
    assert_non_null(strstr(err.msg, "too long"));
}

// A missing dataset: the message names the directory and the rule.
static void test_message(void **state) {
    (void)state;
    unsetenv("DFM_DATA");
    Dataset ds;
    DfmError err = {0};
    assert_int_not_equal(dataset_open(&ds, "../shared/data/SCAPE_r", NULL, NULL, &err), 0);
    assert_non_null(strstr(err.msg, "dataset '../shared/data/SCAPE_r': no such directory"));
    assert_non_null(strstr(err.msg, "$DFM_DATA/X"));
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rule),
        cmocka_unit_test(test_message),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
