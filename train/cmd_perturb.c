// dfm perturb SRC_DIR --out DIR [options]: perturbed copies of a dataset's shapes with the
// ground truth carried through (train/perturb.h), one dataset per variant under DIR.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/timer.h"
#include "train/cli_args.h"
#include "train/commands.h"
#include "train/data_dir.h"
#include "train/perturb.h"

static int parse_variants(const char *s, bool want[PERTURB_N_KINDS]) {
    char buf[256];
    if (snprintf(buf, sizeof buf, "%s", s) >= (int)sizeof buf) return -1;
    for (int k = 0; k < PERTURB_N_KINDS; k++) want[k] = false;
    int n = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        int k = perturb_kind_from_name(tok);
        if (k < 0) return -1;
        want[k] = true;
        n++;
    }
    return n > 0 ? 0 : -1;
}

static int variants_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    return parse_variants(value, o->target);
}

// MIN:MAX vertex counts: two integers, 4 <= MIN <= MAX <= 10^8 (target: int[2]).
static int vertex_range_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    int *r = o->target, lo, hi;
    const char *colon = strchr(value, ':');
    char first[32];
    if (!colon || colon - value >= (long)sizeof first) return -1;
    memcpy(first, value, (size_t)(colon - value));
    first[colon - value] = '\0';
    if (cli_parse_int(first, 4, 100000000, &lo) || cli_parse_int(colon + 1, lo, 100000000, &hi)) return -1;
    r[0] = lo;
    r[1] = hi;
    return 0;
}

int cmd_perturb(int argc, char **argv) {
    PerturbOptions opt = perturb_default_options();
    const PerturbOptions d = opt;
    bool want[PERTURB_N_KINDS];
    for (int k = 0; k < PERTURB_N_KINDS; k++) want[k] = true;
    const char *out = NULL, *list = "test.txt";
    bool floor = false;
    int decimate[2] = {opt.decimate_min, opt.decimate_max}, aniso[2] = {opt.aniso_min, opt.aniso_max};
    char about[2048];
    snprintf(about, sizeof about,
             "Writes perturbed copies of the shapes listed in SRC_DIR/FILE (default test.txt), with their\n"
             "ground truth carried through, as datasets DIR/<variant>/ (off/, corres/, test.txt) that\n"
             "'dfm eval --data DIR/<variant> --test' reads. Variants (default: all):\n"
             "  aniso     remeshed with edge lengths changing R-fold along x: dense on one side, coarse on\n"
             "            the other, about MIN..MAX vertices (default %d:%d, R = %g)\n"
             "  decimate  quadric edge collapse to MIN..MAX vertices (default %d:%d)\n"
             "  noise     vertices moved along their normals, sigma = F x the mean edge length (default %g)\n"
             "  shuffle   vertex order only\n"
             "Every variant's vertex order is also shuffled unless --no-shuffle. Everything is drawn from\n"
             "--seed (default %llu) and the shape names: the same command writes the same files.",
             d.aniso_min, d.aniso_max, d.aniso_ratio, d.decimate_min, d.decimate_max, d.noise_sigma,
             (unsigned long long)d.seed);
    const CliOption options[] = {
        {"out", 0, CLI_STRING, &out, "DIR", "the output directory (one dataset per variant)", .what = "a directory"},
        {"seed", 0, CLI_U64, &opt.seed, "S", "the seed of every random choice", .lo = 0, .hi = 0,
         .what = "a non-negative integer"},
        {"variants", 0, CLI_CALL, want, "LIST", "comma-separated: aniso, decimate, noise, shuffle (default all)",
         .call = variants_option, .what = "a comma-separated list of aniso, decimate, noise, shuffle"},
        {"list", 0, CLI_STRING, &list, "FILE", "the shapes to perturb: a list in SRC_DIR (default test.txt)",
         .what = "a file name"},
        {"noise-sigma", 0, CLI_REAL, &opt.noise_sigma, "F", "noise: sigma in mean edge lengths", .lo = 0, .hi = 10},
        {"decimate", 0, CLI_CALL, decimate, "MIN:MAX", "decimate: the vertex counts", .call = vertex_range_option,
         .what = "MIN:MAX vertex counts, 4 <= MIN <= MAX"},
        {"aniso", 0, CLI_CALL, aniso, "MIN:MAX", "aniso: the vertex counts", .call = vertex_range_option,
         .what = "MIN:MAX vertex counts, 4 <= MIN <= MAX"},
        {"aniso-ratio", 0, CLI_REAL, &opt.aniso_ratio, "R", "aniso: the ratio R of edge lengths", .lo = 1, .hi = 100},
        {"no-shuffle", 0, CLI_UNSET, &opt.shuffle, NULL, "keep each variant's vertex order", .what = NULL},
        {"floor", 0, CLI_FLAG, &floor, NULL, "also score the ground-truth map itself on all pairs (dfm eval's protocol)",
         .what = NULL},
    };
    const CliCommand cmd = {
        .name = "perturb",
        .synopsis = "SRC_DIR --out DIR [--seed S] [--variants LIST] [--list FILE] [--noise-sigma F]\n"
                    "                   [--decimate MIN:MAX] [--aniso MIN:MAX] [--aniso-ratio R] [--no-shuffle] [--floor]",
        .about = about,
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .notes = "SRC_DIR: " DATA_DIR_RULE_HELP ".",
        .max_pos = 1,
        .pos_names = "SRC_DIR",
    };
    const char *pos[1];
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    if (prc != CLI_CONTINUE) return prc;
    if (!n_pos || !out) return cli_usage_error(&cmd, "missing %s", !n_pos ? "SRC_DIR" : "--out DIR");
    char src[4096];  // found by the rule of data_dir.h
    DfmError derr = {0};
    if (data_dir_resolve(src, sizeof src, pos[0], &derr) < 0) {
        fprintf(stderr, "dfm perturb: %s\n", derr.msg);
        return 1;
    }
    opt.decimate_min = decimate[0], opt.decimate_max = decimate[1];
    opt.aniso_min = aniso[0], opt.aniso_max = aniso[1];
    DfmError err = {0};
    double t0 = dfm_now_ms();
    if (perturb_dataset_write(src, list, out, want, &opt, floor, stdout, &err)) {
        // Messages of train/perturb.c start with "perturb: "; others (reading the data) do not.
        fprintf(stderr, "dfm %s%s\n", strncmp(err.msg, "perturb: ", 9) ? "perturb: " : "", err.msg);
        return 1;
    }
    printf("written under %s in %.1f s (seed %llu)\n", out, (dfm_now_ms() - t0) / 1000, (unsigned long long)opt.seed);
    return 0;
}
