// dfm set-eval CKPT --set eval.KEY=VALUE ... [--out NEW]
//
// Changes how a trained network is used, not what it is: the eval section of the config stored
// in a checkpoint (eval.fmap_k, eval.zoomout, eval.pointmap, ...), which dfm eval and dfm match
// --model take as their defaults. Only eval.* keys: every other key says how the network was
// trained and must stay true. The weights, the optimiser state, the step and every other
// metadata entry are copied byte for byte (checkpoint_write_with_config), so `dfm inspect` of
// the two files differs only in the config lines. Without --out the checkpoint is replaced
// (atomically). The new config is checked as every config is (config_validate) before anything
// is written.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "train/checkpoint.h"
#include "train/cli_args.h"
#include "train/commands.h"
#include "train/config.h"
#include "train/pipeline.h"

typedef struct EvalSets {
    const char *items[64];
    int n;
} EvalSets;

static int add_eval_set(const CliOption *o, const char *value, DfmError *err) {
    EvalSets *l = o->target;
    if (strncmp(value, "eval.", 5))
        return dfm_error_set(err, "only eval.* keys can change in a trained checkpoint (the others say how it was "
                                  "trained)");
    if (l->n == (int)(sizeof l->items / sizeof l->items[0])) return dfm_error_set(err, "given more than %d times", l->n);
    l->items[l->n++] = value;
    return 0;
}

int cmd_set_eval(int argc, char **argv) {
    EvalSets sets = {.n = 0};
    const char *out = NULL;
    const CliOption options[] = {
        {"set", 0, CLI_CALL, &sets, "KEY=VALUE",
         "the new value of one eval.* key (repeatable; e.g. --set eval.fmap_k=128)", .call = add_eval_set,
         .what = "eval.key=value"},
        {"out", 0, CLI_STRING, &out, "NEW", "write the changed checkpoint here (default: replace CKPT)",
         .what = "a file name"},
    };
    const CliCommand cmd = {
        .name = "set-eval",
        .synopsis = "CKPT --set eval.KEY=VALUE ... [--out NEW]",
        .about = "Sets eval.* keys of the config stored in a checkpoint: the defaults dfm eval and dfm match\n"
                 "--model use (e.g. eval.fmap_k, the map's size at inference, chosen on validation pairs).\n"
                 "The weights and every other entry are copied unchanged.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = 1,
        .pos_names = "CKPT",
    };
    const char *pos[1];
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    if (prc != CLI_CONTINUE) return prc;
    if (!n_pos) return cli_usage_error(&cmd, "no checkpoint given");
    if (!sets.n) return cli_usage_error(&cmd, "nothing to set: give --set eval.KEY=VALUE");
    const char *ckpt = pos[0];
    DfmError err = {0};
    char *new_yaml = NULL;
    int rc = 1;
    DfmConfig cfg;
    if (pipeline_checkpoint_config(&cfg, ckpt, &err)) goto done;
    for (int i = 0; i < sets.n; i++)
        if (config_set(&cfg, sets.items[i], &err)) {
            rc = 2;
            goto done;
        }
    if (config_validate(&cfg, ckpt, &err)) {
        rc = 2;
        goto done;
    }
    new_yaml = config_to_yaml(&cfg);
    if (!new_yaml) {
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    if (checkpoint_write_with_config(ckpt, out ? out : ckpt, new_yaml, &err)) goto done;
    printf("%s: %d eval key%s set", out ? out : ckpt, sets.n, sets.n == 1 ? "" : "s");
    for (int i = 0; i < sets.n; i++) printf("%s %s", i ? "," : ":", sets.items[i]);
    printf("\n");
    rc = 0;
done:
    if (rc) fprintf(stderr, "dfm set-eval: %s\n", err.msg);
    free(new_yaml);
    return rc;
}
