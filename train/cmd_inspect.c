// dfm inspect CKPT [--no-config]
//
// Prints what a checkpoint holds, one item per line in a fixed format, so that two checkpoints
// can be compared with diff (the path itself is not printed):
//   format dfm.checkpoint.1
//   dtype F32
//   step 600
//   optim.step 600
//   threads 2
//   meta <key> <value>                       every other metadata entry but the config and the
//                                            file checksum, sorted by key (e.g. val.best_x100)
//   tensor <name> <dtype> (<d0>, <d1>) <h>   in file order; h = 16 hex digits of dfm_hash64
//                                            (core/hash.h, seed 0) of the tensor's raw bytes
//   tensors <count> <bytes> <h>              h: the tensors' hashes combined in file order
//   config                                   then the stored YAML, each line indented by 2
// Missing metadata prints as "-". The file is read and validated as every checkpoint load is
// (checkpoint_open: safetensors structure, sizes, the file checksum, the format): a missing,
// truncated or altered file is an error naming it and the defect, exit code 1.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hash.h"
#include "core/safetensors.h"
#include "train/checkpoint.h"
#include "train/cli_args.h"
#include "train/commands.h"

static const char *meta_or_dash(const StFile *f, const char *key) {
    const char *v = st_meta_get(f, key);
    return v ? v : "-";
}

static int cmp_meta_key(const void *a, const void *b) {
    return strcmp((*(const StMeta *const *)a)->key, (*(const StMeta *const *)b)->key);
}

// The printed keys, in this order; everything else goes to the sorted "meta" lines.
static const char *const FIXED_KEYS[] = {"format", "dtype", "step", "optim.step", "threads"};
#define N_FIXED (int)(sizeof FIXED_KEYS / sizeof FIXED_KEYS[0])

static int is_listed(const char *key) {
    if (!strcmp(key, "config") || !strcmp(key, ST_CHECKSUM_KEY)) return 1;
    for (int i = 0; i < N_FIXED; i++)
        if (!strcmp(key, FIXED_KEYS[i])) return 1;
    return 0;
}

// A metadata value on one line: newlines and tabs escaped.
static void print_value(const char *v) {
    for (; *v; v++) {
        if (*v == '\n') fputs("\\n", stdout);
        else if (*v == '\t') fputs("\\t", stdout);
        else putchar(*v);
    }
}

static int print_checkpoint(const StFile *f, int with_config) {
    for (int i = 0; i < N_FIXED; i++) printf("%s %s\n", FIXED_KEYS[i], meta_or_dash(f, FIXED_KEYS[i]));
    const StMeta **other = malloc(sizeof(*other) * (size_t)(f->n_meta + 1));
    if (!other) return -1;
    int n_other = 0;
    for (int i = 0; i < f->n_meta; i++)
        if (!is_listed(f->meta[i].key)) other[n_other++] = &f->meta[i];
    qsort(other, (size_t)n_other, sizeof(*other), cmp_meta_key);
    for (int i = 0; i < n_other; i++) {
        printf("meta %s ", other[i]->key);
        print_value(other[i]->value);
        putchar('\n');
    }
    free(other);
    uint64_t all = 0;
    size_t bytes = 0;
    for (int i = 0; i < f->n_tensors; i++) {
        const StTensor *t = &f->tensors[i];
        const size_t n = t->end - t->begin;
        const uint64_t h = dfm_hash64(st_tensor_data(f, t), n, 0);
        printf("tensor %s %s (", t->name, st_dtype_name(t->dtype));
        for (int d = 0; d < t->ndim; d++) printf("%s%lld", d ? ", " : "", (long long)t->shape[d]);
        printf(") %016llx\n", (unsigned long long)h);
        all = dfm_hash_combine(all, h);
        bytes += n;
    }
    printf("tensors %d %zu %016llx\n", f->n_tensors, bytes, (unsigned long long)all);
    if (with_config) {
        const char *c = st_meta_get(f, "config");
        if (!c) {
            printf("config -\n");
        } else {
            printf("config\n");
            while (*c) {
                const char *nl = strchr(c, '\n');
                const int len = nl ? (int)(nl - c) : (int)strlen(c);
                printf("  %.*s\n", len, c);
                c += len + (nl ? 1 : 0);
            }
        }
    }
    return 0;
}

int cmd_inspect(int argc, char **argv) {
    bool with_config = true;
    const CliOption options[] = {
        {"no-config", 0, CLI_UNSET, &with_config, NULL, "leave out the stored config", .what = NULL},
    };
    const CliCommand cmd = {
        .name = "inspect",
        .synopsis = "CHECKPOINT [--no-config]",
        .about = "Prints a checkpoint's format, step, thread count and other metadata, one line per\n"
                 "tensor (name, dtype, shape, a checksum of its bytes) and the stored config, in a\n"
                 "fixed format: 'diff <(dfm inspect A) <(dfm inspect B)' compares two checkpoints.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = -1,
        .pos_names = "CHECKPOINT",
    };
    const char **pos = malloc(sizeof(char *) * (size_t)(argc > 1 ? argc : 1));
    if (!pos) return 1;
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    const char *path = n_pos ? pos[0] : NULL, *second = n_pos > 1 ? pos[1] : NULL;
    free(pos);
    if (prc != CLI_CONTINUE) return prc;
    if (second) {
        fprintf(stderr, "dfm inspect: one checkpoint at a time ('%s' and '%s'); to compare two:\n"
                        "  diff <(dfm inspect A) <(dfm inspect B)\n", path, second);
        return 2;
    }
    if (!path) return cli_usage_error(&cmd, "no checkpoint given");
    StFile f;
    DfmError err = {0};
    if (checkpoint_open(&f, path, &err)) {
        fprintf(stderr, "dfm inspect: %s\n", err.msg);
        return 1;
    }
    int rc = print_checkpoint(&f, with_config);
    st_free(&f);
    if (rc) {
        fprintf(stderr, "dfm inspect: %s: out of memory\n", path);
        return 1;
    }
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "dfm inspect: could not write the output\n");
        return 1;
    }
    return 0;
}
