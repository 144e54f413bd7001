// Helpers shared by the benchmarks (header-only): medians of repeated timings and the
// process CPU time.
#ifndef DFM_BENCH_UTIL_H
#define DFM_BENCH_UTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "train/cli_args.h"

// qsort order of doubles, ascending.
static inline int bench_cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

// The median of v (n ≥ 1); sorts v in place.
static inline double bench_median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, bench_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// CPU time of the whole process (all threads) in ms.
static inline double bench_cpu_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// The command line of a benchmark: options only, no positional arguments; messages and --help
// say "bench/run NAME" (cli_args.h). Returns CLI_CONTINUE to run, else the exit code (0 after
// --help, 2 after a usage error, its message printed).
static inline int bench_parse_options(const char *name, const char *synopsis, const char *about,
                                      const CliOption *options, int n_options, int argc, char **argv) {
    const CliCommand cmd = {.name = name, .synopsis = synopsis, .about = about, .options = options,
                            .n_options = n_options, .max_pos = 0, .program = "bench/run"};
    const char *pos[1];
    int n_pos;
    return cli_parse(&cmd, argc, argv, pos, &n_pos);
}
#define BENCH_N_OPTIONS(table) (int)(sizeof(table) / sizeof(table)[0])

// CLI_CALL parser of --split test|val; target: bool, true for val.
static inline int bench_split_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;  // cli_parse's message: "--split needs test or val (got 'VALUE')"
    if (strcmp(value, "test") && strcmp(value, "val")) return -1;
    *(bool *)o->target = !strcmp(value, "val");
    return 0;
}

enum { BENCH_LIST_MAX = 16 };  // values in a comma-separated list option

// A list option's target: comma-separated integers, each in [lo, hi], at most BENCH_LIST_MAX
// (more are refused, not cut). lo and hi are set by the benchmark with the defaults in v.
typedef struct BenchIntList {
    int v[BENCH_LIST_MAX];
    int n;
    int lo, hi;
} BenchIntList;

// CLI_CALL parser of a BenchIntList (the option's .what says the rule in cli_parse's message).
static inline int bench_int_list_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;  // cli_parse's message: "--opt needs <what> (got 'VALUE')"
    BenchIntList *l = o->target;
    int v[BENCH_LIST_MAX], n = 0;
    const char *s = value;
    for (;;) {
        char *end;
        long x = strtol(s, &end, 10);
        if (end == s || x < l->lo || x > l->hi || n == BENCH_LIST_MAX) return -1;
        v[n++] = (int)x;
        if (*end == '\0') break;
        if (*end != ',') return -1;
        s = end + 1;
    }
    memcpy(l->v, v, sizeof(int) * (size_t)n);
    l->n = n;
    return 0;
}

enum { BENCH_NAME_LEN = 128 };  // a shape name in a dataset list, with its terminator

// The shape names of a dataset list file (one per line, blank lines skipped), the last `last`
// of them when last > 0, at most cap. Returns the count, or -1 when the file cannot be read.
// Names longer than BENCH_NAME_LEN - 1 are cut.
static inline int bench_read_names(char (*names)[BENCH_NAME_LEN], int cap, const char *path, int last) {
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    int n = 0;
    char line[BENCH_NAME_LEN];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0]) n++;
    }
    rewind(f);
    int first = last > 0 && last < n ? n - last : 0, i = 0, m = 0;
    while (m < cap && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (!line[0]) continue;
        if (i++ >= first) memcpy(names[m++], line, sizeof line);
    }
    fclose(f);
    return m;
}

#endif
