// Where a dataset directory is: the one rule of dfm train (data.dir), dfm eval (--data, or the
// data.dir a checkpoint recorded), dfm perturb (SRC_DIR).
//
// A dataset directory D that exists is used as it is. One that does not exist is looked up by
// its last path component X in the data directory: $DFM_DATA/X when the environment variable
// DFM_DATA is set (and not empty), else DATA_DIR_DEFAULT/X. So the shipped configs'
// `data.dir: ../shared/data/FAUST_r`, a config's `data.dir: FAUST_r`, and a shipped checkpoint's
// recorded /work/shared/data/FAUST_r all find $DFM_DATA/FAUST_r on a machine where the data
// lives elsewhere. When neither exists, D is kept, and opening it fails with a message that
// names D and this rule (DATASET_LAYOUT_HELP, dataset.h).
#ifndef DFM_TRAIN_DATA_DIR_H
#define DFM_TRAIN_DATA_DIR_H

#include <stddef.h>

#include "core/error.h"

// The data directory when DFM_DATA is not set: beside the repository, from its root.
#define DATA_DIR_DEFAULT "../shared/data"

// The rule in one line, for messages and help texts.
#define DATA_DIR_RULE_HELP                                                                         \
    "A dataset directory that does not exist is looked up by its last component X as "            \
    "$DFM_DATA/X (DFM_DATA: the directory that holds FAUST_r/ and SMAL_r/; default " DATA_DIR_DEFAULT ")"

// Inputs:  dir, a dataset directory as configured or given; the environment (DFM_DATA).
// Outputs: out (n bytes): dir, or the directory found by the rule above.
// Returns 1 when out is the looked-up directory, 0 when out is dir, -1 with err set when a
//          path does not fit in n bytes.
int data_dir_resolve(char *out, size_t n, const char *dir, DfmError *err);

#endif
