// CLI_CALL parsers (cli_args.h) shared by several commands' option tables: the --render-up /
// --render-front picture options (viz/pair_image.h) and --pointmap (config's eval.pointmap).
#ifndef DFM_TRAIN_CLI_CALLBACKS_H
#define DFM_TRAIN_CLI_CALLBACKS_H

#include "train/cli_args.h"

// target: VizPairImageOptions; the option's own name (--render-up, --render-front) picks the field.
int cli_render_option(const CliOption *o, const char *value, DfmError *err);
// target: int, set to a CfgPointmap from "fmap" or "features".
int cli_pointmap_option(const CliOption *o, const char *value, DfmError *err);

#endif
