// dfm: the command-line program. Each subcommand lives in its own cmd_*.c file.
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "train/commands.h"
#include "train/data_dir.h"

typedef struct Command {
    const char *name;
    int (*run)(int argc, char **argv);  // argv[0] is the subcommand name
    const char *summary;
} Command;

static const Command COMMANDS[] = {
    {"train", cmd_train, "train a deep functional map from a YAML config"},
    {"eval", cmd_eval, "evaluate a checkpoint on test pairs"},
    {"match", cmd_match, "match two meshes: axiomatic (WKS + functional map), or a trained model (--model)"},
    {"transfer", cmd_transfer, "carry per-vertex values (labels, functions) through a map"},
    {"precompute", cmd_precompute, "build (or load from the cache) mesh operators"},
    {"demo-data", cmd_demo_data, "write the procedural demo dataset (no download needed)"},
    {"perturb", cmd_perturb, "perturbed copies of a dataset (remeshed, decimated, noisy, shuffled) with ground truth"},
    {"inspect", cmd_inspect, "print a checkpoint's metadata, tensors and checksums (diff-able)"},
    {"set-eval", cmd_set_eval, "set eval.* keys of a checkpoint's stored config (how it is used; weights unchanged)"},
};
#define N_COMMANDS (int)(sizeof COMMANDS / sizeof COMMANDS[0])

static void usage(FILE *f) {
    fprintf(f, "usage: dfm COMMAND [options]\n\ncommands:\n");
    for (int i = 0; i < N_COMMANDS; i++) fprintf(f, "  %-11s %s\n", COMMANDS[i].name, COMMANDS[i].summary);
    fprintf(f, "\nRun 'dfm COMMAND --help' for the options of a command.\n");
}

// The commands with all their options (each command prints its own from its option table).
static void full_help(void) {
    printf("usage: dfm COMMAND [options]\n\ncommands and their options:\n");
    for (int i = 0; i < N_COMMANDS; i++) {
        printf("\n  %-11s %s\n", COMMANDS[i].name, COMMANDS[i].summary);
        fflush(stdout);
        char *args[] = {(char *)COMMANDS[i].name, "--help-brief", NULL};
        COMMANDS[i].run(2, args);
    }
    printf("\nEvery command also takes -h, --help (what each option does). Exit codes: 0 done,\n"
           "1 failure (the message says what and where), 2 usage error.\n"
           "Datasets (FAUST_r, SMAL_r: README.md, section \"Data\"): " DATA_DIR_RULE_HELP ".\n");
}

// libgomp reads its wait policy once, when the program loads. Idle OpenMP workers that
// spin for long (the default: 300,000 spins, milliseconds) fight OpenBLAS and everything else
// for the cores; on this 2-core machine under load that made the eigensolver 17x slower.
// Sleeping at once (OMP_WAIT_POLICY=PASSIVE) cost 11% of a FAUST_r training step instead
// (0.333 s against 0.296 s: every parallel region then wakes its workers through the kernel).
// A short spin keeps both: unless the user chose, set GOMP_SPINCOUNT=10000 (tens of µs) and
// re-execute ourselves once (the environment then carries it).
static void ensure_short_omp_spin(char **argv) {
    if (getenv("OMP_WAIT_POLICY") || getenv("GOMP_SPINCOUNT")) return;
    if (setenv("GOMP_SPINCOUNT", "10000", 1) != 0) return;
    execv("/proc/self/exe", argv);
    // exec failed (no /proc): carry on with the default policy.
}

// Training on a dataset too large to keep in memory prepares two shapes per step (about 15 MB
// each on FAUST_r) and frees them after it. glibc hands such blocks back to the kernel on free
// (mmap above M_MMAP_THRESHOLD, heap trimming above M_TRIM_THRESHOLD), so every step faulted
// its pages in again: 10,000 minor faults and 80 ms of kernel time per step (FAUST_r, 150 steps:
// 1.6 M faults, 12.7 s system time; 0.11 M and 3.0 s with this).
// Keeping freed memory in the process costs nothing beyond the peak, which is reached anyway.
static void keep_freed_memory(void) {
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

int main(int argc, char **argv) {
    ensure_short_omp_spin(argv);
    keep_freed_memory();
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        full_help();
        return 0;
    }
    for (int i = 0; i < N_COMMANDS; i++)
        if (!strcmp(argv[1], COMMANDS[i].name)) return COMMANDS[i].run(argc - 1, argv + 1);
    fprintf(stderr, "dfm: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
