// The command-line parser (train/cli_args.h): values land in their targets, the numeric rule
// (end and errno checks, inclusive ranges), the ZoomOut range rule, options in any order and
// "--opt=value", abbreviations and unknown options refused with exit 2 and a message naming the
// option, a missing value named, two-value options, --help listing every option of the table.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmap/zoomout_range.h"
#include "train/cli_args.h"

typedef struct Targets {
    const char *out;
    int k;
    double w;
    uint64_t seed;
    bool flag, keep;
    CliKRange zoom;
    const char *pair[2];
    int calls;
} Targets;

static int count_call(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    Targets *t = o->target;
    if (!strcmp(value, "bad")) return -1;
    if (!strcmp(value, "worse")) return dfm_error_set(err, "'%s' is worse than bad", value);
    t->calls++;
    return 0;
}

// Parses `args` (NULL-terminated, after the command name) into t; stderr and stdout of the
// parse are captured into err_text / out_text (may be NULL). Returns cli_parse's result.
static int parse(Targets *t, const char **pos, int *n_pos, char *err_text, char *out_text, ...) {
    memset(t, 0, sizeof *t);
    t->keep = true;
    const CliOption options[] = {
        {"out", 0, CLI_STRING, &t->out, "FILE", "the output", .what = "a path"},
        {"k", 0, CLI_INT, &t->k, "K", "a size", .lo = 2, .hi = 300},
        {"weight", 0, CLI_REAL, &t->w, "W", "a weight\nsecond line of help", .lo = 0, .hi = 10},
        {"seed", 0, CLI_U64, &t->seed, "S", "a seed", .lo = 0, .hi = 0},
        {"verbose", 'v', CLI_FLAG, &t->flag, NULL, "talk", .what = NULL},
        {"no-keep", 0, CLI_UNSET, &t->keep, NULL, "do not keep", .what = NULL},
        {"zoomout", 0, CLI_KRANGE, &t->zoom, "K0:K1", "zoom", .what = NULL},
        {"gt", 0, CLI_PAIR, t->pair, "A B", "two files", .what = "two files, A B"},
        {"call", 0, CLI_CALL, t, "X", "a callback", .call = count_call},
        {"out-dir", 0, CLI_STRING, &t->out, "DIR", "a name that starts like another", .what = NULL},
    };
    const CliCommand cmd = {.name = "test", .synopsis = "A [B] [options]", .about = "About the test command.",
                            .options = options, .n_options = (int)(sizeof options / sizeof options[0]),
                            .notes = "Notes after the options.", .max_pos = 2, .pos_names = "A B"};
    char *argv[32];
    int argc = 0;
    argv[argc++] = "test";
    va_list ap;
    va_start(ap, out_text);
    for (const char *a; (a = va_arg(ap, const char *));) argv[argc++] = (char *)a;
    va_end(ap);
    argv[argc] = NULL;
    fflush(stdout);
    fflush(stderr);
    FILE *ef = tmpfile(), *of = tmpfile();
    assert_non_null(ef);
    assert_non_null(of);
    int save_err = dup(2), save_out = dup(1);
    dup2(fileno(ef), 2);
    dup2(fileno(of), 1);
    int rc = cli_parse(&cmd, argc, argv, pos, n_pos);
    fflush(stdout);
    fflush(stderr);
    dup2(save_err, 2);
    dup2(save_out, 1);
    close(save_err);
    close(save_out);
    char *bufs[2] = {err_text, out_text};
    FILE *fs[2] = {ef, of};
    for (int i = 0; i < 2; i++) {
        if (bufs[i]) {
            rewind(fs[i]);
            size_t n = fread(bufs[i], 1, 8191, fs[i]);
            bufs[i][n] = '\0';
        }
        fclose(fs[i]);
    }
    return rc;
}

static void test_values(void **state) {
    (void)state;
    Targets t;
    const char *pos[2];
    int n;
    char e[8192];
    assert_int_equal(parse(&t, pos, &n, e, NULL, "a", "--out", "o.txt", "--k", "300", "--weight=2.5", "-v", "b",
                           "--seed", "18446744073709551615", "--no-keep", "--zoomout", "30:100", "--gt", "x",
                           "y", "--call", "ok", "--call", "ok", NULL),
                     CLI_CONTINUE);
    assert_string_equal(e, "");
    assert_int_equal(n, 2);
    assert_string_equal(pos[0], "a");
    assert_string_equal(pos[1], "b");
    assert_string_equal(t.out, "o.txt");
    assert_int_equal(t.k, 300);
    assert_true(t.w == 2.5);
    assert_true(t.seed == UINT64_MAX);
    assert_true(t.flag);
    assert_false(t.keep);
    assert_true(t.zoom.given && !t.zoom.none && t.zoom.k0 == 30 && t.zoom.k1 == 100);
    assert_string_equal(t.pair[0], "x");
    assert_string_equal(t.pair[1], "y");
    assert_int_equal(t.calls, 2);
    // "none", and "--" ending the options.
    assert_int_equal(parse(&t, pos, &n, e, NULL, "--zoomout", "none", "--", "--k", NULL), CLI_CONTINUE);
    assert_true(t.zoom.given && t.zoom.none && t.zoom.k0 == 0 && t.zoom.k1 == 0);
    assert_int_equal(n, 1);
    assert_string_equal(pos[0], "--k");
    // A lone "-" is a positional argument.
    assert_int_equal(parse(&t, pos, &n, e, NULL, "-", NULL), CLI_CONTINUE);
    assert_int_equal(n, 1);
}

// Each bad command line: exit 2 and a message naming the option and what it needs.
static void test_errors(void **state) {
    (void)state;
    Targets t;
    const char *pos[2];
    int n;
    char e[8192];
    struct {
        const char *want;
        const char *args[6];
    } cases[] = {
        {"--k needs an integer in [2, 300] (got 'abc')", {"--k", "abc"}},
        {"--k needs an integer in [2, 300] (got '301')", {"--k", "301"}},
        {"--k needs an integer in [2, 300] (got '1')", {"--k", "1"}},
        {"--k needs an integer in [2, 300] (got '99999999999999999999')", {"--k", "99999999999999999999"}},
        {"--k needs an integer in [2, 300] (got '12x')", {"--k", "12x"}},
        {"--k needs an integer in [2, 300] (got ' 12')", {"--k", " 12"}},
        {"--k needs an integer in [2, 300] (got '')", {"--k="}},
        {"--k needs an integer in [2, 300]", {"--k"}},
        {"--weight needs a number in [0, 10] (got 'nan')", {"--weight", "nan"}},
        {"--weight needs a number in [0, 10] (got '1e999')", {"--weight", "1e999"}},
        {"--weight needs a number in [0, 10] (got '-0.5')", {"--weight", "-0.5"}},
        {"--seed needs an integer >= 0 (got '-1')", {"--seed", "-1"}},
        {"--seed needs an integer >= 0 (got '18446744073709551616')", {"--seed", "18446744073709551616"}},
        {"--out needs a path (got '')", {"--out", ""}},
        {"--zoomout '80:35': expected " FMAP_ZOOMOUT_RANGE_RULE, {"--zoomout", "80:35"}},
        {"--zoomout '35': expected", {"--zoomout", "35"}},
        {"--zoomout '1:100': expected", {"--zoomout", "1:100"}},
        {"--zoomout '30:1025': expected", {"--zoomout", "30:1025"}},
        {"--zoomout '30:100x': expected", {"--zoomout", "30:100x"}},
        {"--gt needs two files, A B (got only 'x')", {"--gt", "x"}},
        {"--gt needs two files, A B (got only 'x')", {"--gt", "x", "--k", "5"}},
        {"--gt needs two files, A B (got none)", {"--gt", "--k", "5"}},
        {"--call needs X (got 'bad')", {"--call", "bad"}},
        {"--call 'worse' is worse than bad", {"--call", "worse"}},
        {"unknown option '--frob'", {"--frob"}},
        {"unknown option '--frob=1'", {"--frob=1"}},
        {"unknown option '-x'", {"-x"}},
        {"unknown option '--verb' (did you mean --verbose?)", {"--verb"}},
        {"unknown option '--wei' (did you mean --weight?)", {"--wei=3"}},
        {"unknown option '--ou'", {"--ou", "x"}},  // ambiguous: --out, --out-dir
        {"--verbose", {"--verbose=1"}},             // a flag takes no value
        {"too many arguments ('c'): expected A B", {"a", "b", "c"}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char **a = cases[i].args;
        int rc = parse(&t, pos, &n, e, NULL, a[0], a[1], a[2], a[3], a[4], a[5], NULL);
        if (rc != 2 || !strstr(e, cases[i].want) || !strstr(e, "dfm test: ") ||
            !strstr(e, "Run 'dfm test --help' for the options."))
            fail_msg("case %zu (%s %s): rc %d, stderr:\n%s\nwanted: %s", i, a[0], a[1] ? a[1] : "", rc, e,
                     cases[i].want);
    }
}

static void test_help(void **state) {
    (void)state;
    Targets t;
    const char *pos[2];
    int n;
    char e[8192], o[8192];
    assert_int_equal(parse(&t, pos, &n, e, o, "--help", NULL), 0);
    assert_string_equal(e, "");
    assert_non_null(strstr(o, "usage: dfm test A [B] [options]\n"));
    assert_non_null(strstr(o, "About the test command."));
    assert_non_null(strstr(o, "Notes after the options."));
    const char *lines[] = {"  --out FILE            the output\n", "  --weight W            a weight\n"
                                                                    "                        second line of help\n",
                           "  -v, --verbose         talk\n", "  --gt A B              two files\n",
                           "  --zoomout K0:K1       zoom\n", "  -h, --help            this text\n"};
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++)
        if (!strstr(o, lines[i])) fail_msg("help lacks '%s':\n%s", lines[i], o);
    assert_int_equal(parse(&t, pos, &n, e, o, "-h", "--frob", NULL), 0);  // help first: nothing else matters
    assert_int_equal(parse(&t, pos, &n, e, o, "--help-brief", NULL), 0);
    const char *names[] = {"--out FILE,", "--k K,", "--weight W,", "--seed S,", "-v, --verbose,", "--no-keep,",
                           "--zoomout K0:K1,", "--gt A B,", "--call X,", "--out-dir DIR"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strstr(o, names[i])) fail_msg("brief help lacks '%s':\n%s", names[i], o);
}

static void test_numbers(void **state) {
    (void)state;
    int i = 7;
    double d = 7;
    uint64_t u = 7;
    assert_int_equal(cli_parse_int("-5", -5, 5, &i), 0);
    assert_int_equal(i, -5);
    assert_int_equal(cli_parse_int("6", -5, 5, &i), -1);
    assert_int_equal(cli_parse_int("", 0, 5, &i), -1);
    assert_int_equal(cli_parse_int("3 ", 0, 5, &i), -1);
    assert_int_equal(i, -5);  // untouched on failure
    assert_int_equal(cli_parse_real("1e-3", 0, 1, &d), 0);
    assert_true(d == 1e-3);
    assert_int_equal(cli_parse_real("inf", 0, INFINITY, &d), -1);
    assert_int_equal(cli_parse_u64("+3", 0, 10, &u), -1);
    assert_int_equal(cli_parse_u64("10", 0, 10, &u), 0);
    assert_true(u == 10);
    int k0 = -1, k1 = -1;
    DfmError err = {0};
    assert_int_equal(fmap_zoomout_range_parse("2:1024", &k0, &k1, &err), 0);
    assert_int_equal(k0, 2);
    assert_int_equal(k1, 1024);
    assert_int_equal(fmap_zoomout_range_parse("30:30", &k0, &k1, &err), 0);
    assert_int_equal(fmap_zoomout_range_parse("+30:40", &k0, &k1, &err), -1);
    assert_int_equal(fmap_zoomout_range_parse("30: 40", &k0, &k1, &err), -1);
    assert_int_equal(fmap_zoomout_range_parse("30:40:50", &k0, &k1, &err), -1);
    assert_int_equal(fmap_zoomout_range_parse(":40", &k0, &k1, &err), -1);
    assert_int_equal(k0, 30);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_values),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_numbers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
