// dfm demo-data DIR [--seed S] [--shapes N --train N]: writes the procedural demo dataset
// (train/demo_data.h) in the FAUST_r layout.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "train/cli_args.h"
#include "train/commands.h"
#include "train/demo_data.h"

int cmd_demo_data(int argc, char **argv) {
    DemoDataOptions opt = demo_data_default_options();
    char about[256];
    snprintf(about, sizeof about,
             "Writes %d procedurally generated shapes with ground truth into DIR (off/, corres/,\n"
             "train.txt, test.txt), the layout of FAUST_r.", opt.n_shapes);
    const CliOption options[] = {
        {"seed", 0, CLI_U64, &opt.seed, "S", "the seed of the shapes (default 1)", .lo = 0, .hi = 0,
         .what = "a non-negative integer"},
        {"shapes", 0, CLI_INT, &opt.n_shapes, "N", "the number of shapes (default 20)", .lo = 2, .hi = 100000},
        {"train", 0, CLI_INT, &opt.n_train, "N", "how many of them are in train.txt (default 14; the rest: test.txt)",
         .lo = 1, .hi = 100000},
    };
    const CliCommand cmd = {
        .name = "demo-data",
        .synopsis = "DIR [--seed S] [--shapes N] [--train N]",
        .about = about,
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = 1,
        .pos_names = "DIR",
    };
    const char *pos[1];
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    if (prc != CLI_CONTINUE) return prc;
    if (!n_pos) return cli_usage_error(&cmd, "missing DIR");
    const char *dir = pos[0];
    DfmError err = {0};
    if (demo_data_write(dir, &opt, &err)) {
        fprintf(stderr, "dfm demo-data: %s\n", err.msg);
        return 1;
    }
    printf("demo data: %d shapes (%d train, %d test) in %s\n", opt.n_shapes, opt.n_train, opt.n_shapes - opt.n_train,
           dir);
    return 0;
}
