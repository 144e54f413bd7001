// Training checkpoints in the safetensors layout (src/core/safetensors.h):
//   tensors   "<param name>"          F32 (rows, cols)   model weights
//             "optim.m.<param name>"  F32 (rows, cols)   Adam first moment
//             "optim.v.<param name>"  F32 (rows, cols)   Adam second moment
//             "rng.state"             U64 (n)            RNG words (training streams)
//   metadata  "format" = "dfm.checkpoint.1", "dtype" = "F32" (or "F64" in the double
//             build), "step", "optim.step", "config" (the resolved YAML), "dfm.checksum",
//             "threads"; with validation (dfm train, eval.every > 0) "val.best_x100" (the lowest
//             validation error so far, %.17g) and "val.best_step" (the step it was measured at)
// Loading validates the whole file and its match with the model before anything is
// copied, so a failed load leaves the model and optimiser untouched.
#ifndef DFM_TRAIN_CHECKPOINT_H
#define DFM_TRAIN_CHECKPOINT_H

#include <stdbool.h>
#include <stdint.h>

#include "autograd/adam.h"
#include "autograd/params.h"
#include "core/error.h"
#include "core/safetensors.h"

#define CKPT_MAX_RNG_WORDS 64

// The validation state of a run: the lowest validation error so far and its step.
typedef struct CheckpointVal {
    double best_x100;  // NAN: not measured yet
    long best_step;    // 0 while not measured
} CheckpointVal;

typedef struct CheckpointInfo {
    long step;                          // training steps done when saved
    uint64_t rng[CKPT_MAX_RNG_WORDS];   // (n_rng)
    int n_rng;
    char *config_yaml;                  // malloc'd (caller frees), or NULL if absent
    int threads;                        // OpenMP threads of the run that wrote it; 0 if not recorded
    bool has_val;                       // val was recorded
    CheckpointVal val;
} CheckpointInfo;

// Inputs: ps the model; opt its optimiser or NULL (weights only); step; rng_words
// (n_rng <= CKPT_MAX_RNG_WORDS); config_yaml or NULL; threads the run's OpenMP thread count
// (metadata 'threads', 0 = not recorded: results are bit-exact per thread count only, so a
// resume compares it); val the validation state or NULL (not recorded). Written atomically.
int checkpoint_save(const char *path, const ParamSet *ps, const Adam *opt, long step, const uint64_t *rng_words,
                    int n_rng, const char *config_yaml, int threads, const CheckpointVal *val, DfmError *err);

// Reads path into ps (every parameter must be present with the same shape, and no other
// tensor may be there) and, when opt is not NULL, into opt (moments and step). info may
// be NULL. Returns 0 or -1 with err naming the file and the mismatch.
int checkpoint_load(const char *path, ParamSet *ps, Adam *opt, CheckpointInfo *info, DfmError *err);

// The same for a file already read and parsed (f), without the format and checksum checks of
// checkpoint_load (path names it in messages). Used by checkpoint_load and the fuzz target.
int checkpoint_load_parsed(const StFile *f, const char *path, ParamSet *ps, Adam *opt, CheckpointInfo *info,
                           DfmError *err);

// A copy of the checkpoint src at dst with its stored config replaced by config_yaml: every
// tensor and every other metadata entry byte for byte, in the same order (the file checksum
// computed anew). dst may be src: written atomically (tmp + rename), src is read first.
// Returns 0 or -1 with err naming the file.
int checkpoint_write_with_config(const char *src, const char *dst, const char *config_yaml, DfmError *err);

// Only the stored config (to build the model before loading it); *yaml malloc'd.
int checkpoint_read_config(const char *path, char **yaml, DfmError *err);

// Reads and validates path as a dfm checkpoint without a model (dfm inspect): everything
// st_read checks (header, offsets, sizes, the file checksum), then the 'format' metadata and the
// presence of the checksum. Returns 0 with f filled (st_free it), or -1 with err naming the file
// and the defect (f untouched).
int checkpoint_open(StFile *f, const char *path, DfmError *err);

#endif
