// CLI_CALL parsers (cli_args.h) shared by several commands' option tables: the --render-up /
// --render-front picture options (viz/pair_image.h) --pointmap (config's eval.pointmap) and on/off switches.
#ifndef DFM_TRAIN_CLI_CALLBACKS_H
#define DFM_TRAIN_CLI_CALLBACKS_H

#include "train/cli_args.h"

// target: VizPairImageOptions; the option's own name (--render-up, --render-front) picks the field.
int cli_render_option(const CliOption *o, const char *value, DfmError *err);
// target: int, set to a CfgPointmap from "fmap" or "features".
int cli_pointmap_option(const CliOption *o, const char *value, DfmError *err);
// target: int, set to 1 from "on" and 0 from "off" (an option that can override a checkpoint's
// true or false; -1 in the target until given).
int cli_on_off_option(const CliOption *o, const char *value, DfmError *err);

#endif
