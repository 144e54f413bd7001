// Config: valid files parse, every error kind names the line, --set is typed and
// rejects unknown keys, the printed YAML reads back to the same config.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <unistd.h>
#include <string.h>

#include "test_util.h"
#include "train/config.h"
#include "train/loss_terms.h"
#include "train/step_cache.h"

static int load(DfmConfig *c, const char *text, DfmError *err) {
    config_defaults(c);
    dfm_error_clear(err);
    return config_load_string(c, text, strlen(text), "t.yaml", err);
}

static void expect_error(const char *text, const char *const *needles) {
    DfmConfig c;
    DfmError err;
    int rc = load(&c, text, &err);
    if (rc == 0) fail_msg("accepted invalid config:\n%s", text);
    for (const char *const *n = needles; *n; n++)
        if (!strstr(err.msg, *n)) fail_msg("message lacks '%s': %s", *n, err.msg);
    print_message("ok: %s\n", err.msg);
}

static void test_defaults_and_empty(void **state) {
    (void)state;
    DfmConfig c;
    DfmError err;
    // A file that sets nothing is refused (it would silently train the demo with defaults).
    assert_int_equal(load(&c, "", &err), -1);
    assert_non_null(strstr(err.msg, "t.yaml: the file is empty (0 bytes)"));
    assert_int_equal(load(&c, "# only a comment\n\n   \n", &err), -1);
    assert_non_null(strstr(err.msg, "only comments and blank lines"));
    assert_int_equal(c.model.width, 128);  // defaults untouched
    assert_string_equal(c.data.train_list, "train.txt");
}

static void test_valid(void **state) {
    (void)state;
    const char *text =
        "# demo\n"
        "data:\n  dir: /tmp/x\n  cache_dir: \"/tmp/cache dir\"\n"
        "model:\n  width: 64\n  n_blocks: 2\n  input: hks\n  dropout: 0.1\n"
        "fmap:\n  k: 20\n  mu: 1e-2\n  mask: resolvent\n  both_directions: false\n"
        "loss:\n  type: supervised\n  w_bij: 1.5\n"
        "optim:\n  type: adamw\n  lr: 5e-4\n  schedule: cosine\n"
        "train:\n  steps: 77\n  seed: 18446744073709551615\n  augment: no\n"
        "eval:\n  zoomout: \"30:100\"\n";
    DfmConfig c;
    DfmError err;
    int rc = load(&c, text, &err);
    if (rc) fail_msg("%s", err.msg);
    assert_string_equal(c.data.dir, "/tmp/x");
    assert_string_equal(c.data.cache_dir, "/tmp/cache dir");
    assert_int_equal(c.model.width, 64);
    assert_int_equal(c.model.n_blocks, 2);
    assert_int_equal(c.model.input, CFG_INPUT_HKS);
    assert_true(c.model.dropout == 0.1);
    assert_int_equal(c.fmap.k, 20);
    assert_true(c.fmap.mu == 1e-2);
    assert_int_equal(c.fmap.mask, CFG_MASK_RESOLVENT);
    assert_false(c.fmap.both_directions);
    assert_int_equal(c.loss.type, CFG_LOSS_SUPERVISED);
    assert_int_equal(c.optim.type, CFG_OPTIM_ADAMW);
    assert_int_equal(c.optim.schedule, CFG_SCHED_COSINE);
    assert_int_equal(c.train.steps, 77);
    assert_true(c.train.seed == UINT64_MAX);
    assert_false(c.train.augment);
    assert_int_equal(c.eval.zoomout_k0, 30);
    assert_int_equal(c.eval.zoomout_k1, 100);
    assert_int_equal(c.model.k_eig, 128);  // untouched default
}

static void test_errors_name_lines(void **state) {
    (void)state;
    // unknown key, line 3
    expect_error("model:\n  width: 64\n  widht: 3\n", (const char *const[]){"t.yaml:3", "unknown key 'widht'", "n_blocks", NULL});
    // unknown section
    expect_error("data:\n  dir: x\nmodle:\n  width: 64\n", (const char *const[]){"t.yaml:3", "'modle'", "fmap", NULL});
    // YAML syntax errors: 1-based line and column of the offending character (libcyaml alone
    // said line 2 for the tab on line 3)
    expect_error("model:\n  width: 3\n bad: : x\n", (const char *const[]){"t.yaml:3:", "YAML syntax error", NULL});
    expect_error("model:\n  width: 8\n\twidth: 3\n",
                 (const char *const[]){"t.yaml:3:1: YAML syntax error", "tab", "spaces, not tabs", NULL});
    expect_error("model:\n  width: 8\nfmap:\n  k: 3\n   mu: 2\n", (const char *const[]){"t.yaml:5:", NULL});
    expect_error("model:\n  width: 8\n  @x: 1\n",
                 (const char *const[]){"t.yaml:3:3: YAML syntax error: found character that cannot start", NULL});
    // wrong type: integer expected
    expect_error("data:\n  dir: x\nmodel:\n  width: abc\n",
                 (const char *const[]){"t.yaml:4", "model.width", "abc", "integer in [1, 4096]", NULL});
    // out of range
    expect_error("fmap:\n  k: 20\n  mu: -1\n", (const char *const[]){"t.yaml:3", "fmap.mu", "[0, 1e+06]", NULL});
    // bad enum lists the allowed values
    expect_error("fmap:\n  mask: foo\n",
                 (const char *const[]){"t.yaml:2", "fmap.mask", "laplacian, resolvent", NULL});
    // bad bool
    expect_error("train:\n\n  augment: maybe\n", (const char *const[]){"t.yaml:3", "true or false", NULL});
    // bad zoomout range
    expect_error("eval:\n  zoomout: 100:30\n", (const char *const[]){"t.yaml:2", "K0:K1", NULL});
    // a mapping where a scalar belongs
    expect_error("model:\n  width:\n    a: 1\n", (const char *const[]){"t.yaml", "line", NULL});
    // YAML syntax error: an unclosed flow sequence, found at the end of the text
    expect_error("model:\n  width: [1, 2\n", (const char *const[]){"t.yaml:3:1: YAML syntax error", NULL});
    // A 1,100-byte value: the echo is cut, the reason ("at most 511 bytes") is kept.
    {
        char *t = malloc(1200);
        strcpy(t, "data:\n  dir: ");
        size_t o = strlen(t);
        memset(t + o, 'a', 1100);
        strcpy(t + o + 1100, "\n");
        expect_error(t, (const char *const[]){"t.yaml:2", "data.dir", "(1100 bytes)", "at most 511 bytes", NULL});
        free(t);
        DfmConfig c;
        DfmError err = {0};
        char *set = malloc(1200);
        strcpy(set, "data.dir=");
        memset(set + 9, 'b', 1100);
        set[1109] = '\0';
        config_defaults(&c);
        assert_int_equal(config_set(&c, set, &err), -1);
        assert_non_null(strstr(err.msg, "at most 511 bytes"));
        free(set);
    }
    // relation between fields
    expect_error("model:\n  k_eig: 20\nfmap:\n  k: 30\n", (const char *const[]){"fmap.k", "k_eig", NULL});
    // integer overflow
    expect_error("train:\n  steps: 99999999999999999999999\n", (const char *const[]){"t.yaml:2", "train.steps", NULL});
}

// The FM layer choice: geomfmaps by default; wtfm with its scales and solve. The Sinkhorn
// term's weight and parameters.
static void test_layer_and_sinkhorn_keys(void **state) {
    (void)state;
    DfmConfig c;
    DfmError err;
    config_defaults(&c);
    assert_int_equal(c.fmap.layer, CFG_LAYER_GEOMFMAPS);
    assert_int_equal(c.fmap.wtfm_scales, 5);
    assert_int_equal(c.fmap.wtfm_solve, CFG_WTFM_SOLVE_PAPER);
    assert_true(c.loss.weight[LOSS_SINKHORN] == 0);
    if (load(&c, "fmap:\n  layer: wtfm\n  wtfm_scales: 1\n  wtfm_solve: lstsq\n  mu: 0\n"
                 "loss:\n  w_sinkhorn: 2\n  sinkhorn_eps: 0.05\n  sinkhorn_iters: 3\n  sinkhorn_samples: 0\n",
             &err))
        fail_msg("%s", err.msg);
    assert_int_equal(c.fmap.layer, CFG_LAYER_WTFM);
    assert_int_equal(c.fmap.wtfm_scales, 1);
    assert_int_equal(c.fmap.wtfm_solve, CFG_WTFM_SOLVE_LSTSQ);
    assert_true(c.loss.weight[LOSS_SINKHORN] == 2 && c.loss.sinkhorn_eps == 0.05);
    assert_int_equal(c.loss.sinkhorn_iters, 3);
    assert_int_equal(c.loss.sinkhorn_samples, 0);
    assert_int_equal(c.loss.sinkhorn_sampling, CFG_SAMPLING_VERTEX);
    // loss.sinkhorn_sampling: printed only when not at its default (configs from before it print
    // as they did), read back when it is.
    char *y = config_to_yaml(&c);
    assert_non_null(y);
    assert_null(strstr(y, "sinkhorn_sampling"));
    free(y);
    if (load(&c, "loss:\n  w_sinkhorn: 1\n  sinkhorn_sampling: area\n", &err)) fail_msg("%s", err.msg);
    assert_int_equal(c.loss.sinkhorn_sampling, CFG_SAMPLING_AREA);
    y = config_to_yaml(&c);
    assert_non_null(y);
    assert_non_null(strstr(y, "sinkhorn_sampling: area"));
    DfmConfig back;
    config_defaults(&back);
    if (config_load_string(&back, y, strlen(y), "printed", &err)) fail_msg("%s", err.msg);
    assert_int_equal(back.loss.sinkhorn_sampling, CFG_SAMPLING_AREA);
    free(y);
    expect_error("loss:\n  w_sinkhorn: 1\n  sinkhorn_sampling: areas\n",
                 (const char *const[]){"t.yaml:3", "loss.sinkhorn_sampling", "vertex, area", NULL});
    expect_error("fmap:\n  layer: wavelet\n", (const char *const[]){"t.yaml:2", "fmap.layer", "geomfmaps, wtfm", NULL});
    expect_error("fmap:\n  wtfm_scales: 0\n", (const char *const[]){"t.yaml:2", "fmap.wtfm_scales", "[1, 32]", NULL});
    expect_error("loss:\n  sinkhorn_eps: 0\n", (const char *const[]){"t.yaml:2", "loss.sinkhorn_eps", NULL});
    // The paper's solve without a regulariser needs P >= k.
    expect_error("model:\n  out_features: 20\nfmap:\n  k: 30\n  layer: wtfm\n  mu: 0\n",
                 (const char *const[]){"out_features (20) >= fmap.k (30)", NULL});
    // eval.fmap_mu and eval.fmap_symmetric: quiet at their defaults (-1: fmap.mu; false), printed
    // and read back when set; a negative weight other than -1, a non-boolean, and mu 0 where
    // the paper's solve needs P >= k are refused.
    config_defaults(&c);
    assert_true(c.eval.fmap_mu == -1 && !c.eval.fmap_symmetric);
    y = config_to_yaml(&c);
    assert_non_null(y);
    assert_null(strstr(y, "fmap_mu"));
    assert_null(strstr(y, "fmap_symmetric"));
    free(y);
    if (load(&c, "eval:\n  fmap_mu: 1.0e-4\n  fmap_symmetric: true\n", &err)) fail_msg("%s", err.msg);
    assert_true(c.eval.fmap_mu == 1e-4 && c.eval.fmap_symmetric);
    y = config_to_yaml(&c);
    assert_non_null(y);
    assert_non_null(strstr(y, "fmap_mu: "));
    assert_non_null(strstr(y, "fmap_symmetric: true"));
    config_defaults(&back);
    if (config_load_string(&back, y, strlen(y), "printed", &err)) fail_msg("%s", err.msg);
    assert_true(back.eval.fmap_mu == 1e-4 && back.eval.fmap_symmetric);
    free(y);
    expect_error("eval:\n  fmap_mu: -0.5\n", (const char *const[]){"eval.fmap_mu", "-1: fmap.mu", NULL});
    expect_error("eval:\n  fmap_mu: -2\n", (const char *const[]){"t.yaml:2", "eval.fmap_mu", NULL});
    expect_error("eval:\n  fmap_symmetric: maybe\n", (const char *const[]){"t.yaml:2", "eval.fmap_symmetric", NULL});
    expect_error("model:\n  out_features: 20\nfmap:\n  k: 30\n  layer: wtfm\neval:\n  fmap_mu: 0\n",
                 (const char *const[]){"eval.fmap_mu = 0", "out_features (20) >= fmap.k (30)", NULL});
}

static void test_set(void **state) {
    (void)state;
    DfmConfig c;
    DfmError err;
    config_defaults(&c);
    dfm_error_clear(&err);
    assert_int_equal(config_set(&c, "optim.lr=2.5e-4", &err), 0);
    assert_true(c.optim.lr == 2.5e-4);
    assert_int_equal(config_set(&c, "model.input=wks", &err), 0);
    assert_int_equal(c.model.input, CFG_INPUT_WKS);
    assert_int_equal(config_set(&c, "data.dir=/a/b=c", &err), 0);  // '=' allowed in the value
    assert_string_equal(c.data.dir, "/a/b=c");
    assert_int_equal(config_set(&c, "model.widht=3", &err), -1);
    assert_non_null(strstr(err.msg, "unknown key 'widht'"));
    assert_non_null(strstr(err.msg, "width"));
    dfm_error_clear(&err);
    assert_int_equal(config_set(&c, "nosuch.k=3", &err), -1);
    assert_non_null(strstr(err.msg, "unknown section"));
    dfm_error_clear(&err);
    assert_int_equal(config_set(&c, "model.width=0", &err), -1);
    assert_non_null(strstr(err.msg, "[1, 4096]"));
    dfm_error_clear(&err);
    assert_int_equal(config_set(&c, "width=3", &err), -1);
    dfm_error_clear(&err);
    assert_int_equal(config_set(&c, "model.width=12x", &err), -1);
    assert_int_equal(c.model.width, 128);  // a rejected value changes nothing
}

static void test_yaml_round_trip(void **state) {
    (void)state;
    DfmConfig a, b;
    DfmError err;
    config_defaults(&a);
    dfm_error_clear(&err);
    assert_int_equal(config_set(&a, "optim.lr=0.1", &err), 0);
    assert_int_equal(config_set(&a, "data.dir=with \"quotes\" and \\", &err), 0);
    assert_int_equal(config_set(&a, "eval.zoomout=30:60", &err), 0);
    assert_int_equal(config_set(&a, "loss.w_pre=123456.789", &err), 0);
    assert_int_equal(config_set(&a, "train.seed=42", &err), 0);
    char *y = config_to_yaml(&a);
    assert_non_null(y);
    config_defaults(&b);
    memset(&b, 0x5a, sizeof b);  // make sure everything is written by the load
    config_defaults(&b);
    int rc = config_load_string(&b, y, strlen(y), "round-trip", &err);
    if (rc) fail_msg("%s\n%s", err.msg, y);
    assert_string_equal(a.data.dir, b.data.dir);
    assert_true(a.optim.lr == b.optim.lr);
    assert_true(a.loss.weight[LOSS_DESC] == b.loss.weight[LOSS_DESC]);
    assert_int_equal(b.eval.zoomout_k1, 60);
    assert_true(b.train.seed == 42);
    char *y2 = config_to_yaml(&b);
    assert_string_equal(y, y2);
    free(y);
    free(y2);
}

// train.batch: 1 by default and then not printed (configs and checkpoints of one pair per step
// read as before the key existed); printed and read back when set; 0 refused.
static void test_batch_key(void **state) {
    (void)state;
    DfmConfig a, b;
    DfmError err = {0};
    config_defaults(&a);
    assert_int_equal(a.train.batch, 1);
    char *y = config_to_yaml(&a);
    assert_null(strstr(y, "batch"));
    free(y);
    assert_int_equal(config_set(&a, "train.batch=8", &err), 0);
    y = config_to_yaml(&a);
    assert_non_null(strstr(y, "  batch: 8\n"));
    config_defaults(&b);
    if (config_load_string(&b, y, strlen(y), "printed", &err)) fail_msg("%s", err.msg);
    assert_int_equal(b.train.batch, 8);
    free(y);
    assert_int_equal(config_set(&a, "train.batch=0", &err), -1);
    assert_non_null(strstr(err.msg, "train.batch"));
}

// The validation keys: printed only when set (a config without validation prints as before
// they existed, so its checkpoints are byte-identical), read back when set; their relations.
static void test_validation_keys(void **state) {
    (void)state;
    DfmConfig a, b;
    DfmError err = {0};
    config_defaults(&a);
    char *y = config_to_yaml(&a);
    assert_null(strstr(y, "val_list"));
    assert_null(strstr(y, "val_last"));
    assert_null(strstr(y, "\n  every:"));
    assert_null(strstr(y, "val_pairs"));
    free(y);
    assert_int_equal(config_set(&a, "data.val_last=10", &err), 0);
    assert_int_equal(config_set(&a, "eval.every=250", &err), 0);
    assert_int_equal(config_set(&a, "eval.val_pairs=20", &err), 0);
    assert_int_equal(config_validate(&a, "t", &err), 0);
    y = config_to_yaml(&a);
    assert_non_null(strstr(y, "  val_last: 10\n"));
    assert_non_null(strstr(y, "  every: 250\n"));
    config_defaults(&b);
    if (config_load_string(&b, y, strlen(y), "printed", &err)) fail_msg("%s", err.msg);
    assert_true(b.data.val_last == 10 && b.eval.every == 250 && b.eval.val_pairs == 20 && !b.data.val_list[0]);
    free(y);
    assert_int_equal(config_set(&a, "data.val_list=val.txt", &err), 0);
    assert_int_equal(config_validate(&a, "t", &err), -1);  // both
    assert_non_null(strstr(err.msg, "keep one"));
    dfm_error_clear(&err);
    config_defaults(&a);
    assert_int_equal(config_set(&a, "eval.every=5", &err), 0);
    assert_int_equal(config_validate(&a, "t", &err), -1);  // nothing to validate on
    assert_non_null(strstr(err.msg, "no validation shapes"));
}

static void test_file(void **state) {
    (void)state;
    DfmConfig c;
    DfmError err;
    config_defaults(&c);
    dfm_error_clear(&err);
    assert_int_equal(config_load_file(&c, "/nonexistent/x.yaml", &err), -1);
    assert_non_null(strstr(err.msg, "/nonexistent/x.yaml"));
    // Every config the repository ships loads without error (a key renamed in config.c
    // without updating configs/ fails here).
    char dirp[512], path[1024];
    snprintf(dirp, sizeof dirp, "%s/configs", test_source_dir());
    DIR *d = opendir(dirp);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t len = strlen(e->d_name);
        if (len < 6 || strcmp(e->d_name + len - 5, ".yaml")) continue;
        snprintf(path, sizeof path, "%s/%s", dirp, e->d_name);
        config_defaults(&c);
        dfm_error_clear(&err);
        if (config_load_file(&c, path, &err)) fail_msg("%s", err.msg);
        if (c.train.init[0]) {  // a fine-tuned config starts from a checkpoint the repository ships
            char init[1600];
            snprintf(init, sizeof init, "%s/%s", test_source_dir(), c.train.init);
            if (access(init, R_OK)) fail_msg("%s: train.init %s is not in the repository", path, c.train.init);
        }
        n++;
    }
    closedir(d);
    assert_true(n >= 10);  // demo, FAUST_r and SMAL_r configs
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_and_empty), cmocka_unit_test(test_valid),
        cmocka_unit_test(test_errors_name_lines), cmocka_unit_test(test_layer_and_sinkhorn_keys), cmocka_unit_test(test_set),
        cmocka_unit_test(test_yaml_round_trip), cmocka_unit_test(test_validation_keys), cmocka_unit_test(test_batch_key),
        cmocka_unit_test(test_file),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
