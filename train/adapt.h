// Test-time adaptation: before a pair is matched, a copy of the trained network is fine-tuned
// on that pair alone with the model's own unsupervised loss (the setting of ULRSSM's published
// numbers, Cao et al., SIGGRAPH 2023, §4.4), then the features of both shapes are taken from
// the adapted network and the weights are put back. Nothing of one pair carries over to the
// next: each pair starts from the checkpoint's weights with a fresh Adam state.
//
// Reproducible: the dropout and loss-sample seeds are a function of train.seed and the two
// shape names, so dfm eval and dfm match give the same adapted map for the same pair (same
// thread count).
#ifndef DFM_TRAIN_ADAPT_H
#define DFM_TRAIN_ADAPT_H

#include "train/cli_args.h"
#include "train/pipeline.h"

#define ADAPT_MAX_SET 16  // --adapt-set options per command

typedef struct AdaptParams {
    int steps;   // Adam updates on the pair (0: no adaptation)
    double lr;   // constant learning rate; <= 0: the checkpoint's optim.lr
    // "loss.key=value" overrides of the checkpoint's loss for the adaptation (--adapt-set);
    // not copied: the strings must outlive the params.
    const char *loss_set[ADAPT_MAX_SET];
    int n_loss_set;
} AdaptParams;

// Checks that a model can be adapted: its loss is unsupervised (the ground truth of a test pair
// is not used). Returns 0 or -1 with err saying what to do.
int adapt_check(const DfmConfig *cfg, const AdaptParams *p, DfmError *err);

// Applies p's loss overrides to cfg (config_set, typed and range-checked as in a config file;
// only loss.* keys, which nothing but the adaptation reads at inference), then adapt_check.
// Overrides without --adapt are refused (they would change nothing). Returns 0 or -1 with err.
int adapt_configure(DfmConfig *cfg, const AdaptParams *p, DfmError *err);

#define ADAPT_SET_HELP                                                                         \
    "change a key of the loss the adaptation uses (repeatable), typed and checked as\n" \
    "in a config file, e.g. --adapt-set loss.sinkhorn_sampling=area"

// CLI_CALL parser of --adapt-set (cli_args.h): target AdaptParams, appends the value.
int adapt_set_option(const CliOption *o, const char *value, DfmError *err);

// Fine-tunes m->net on the pair (x, y) for p->steps steps of the model's loss (both directions,
// as training), extracts the spectral descriptors of both shapes from the adapted network
// (evaluation mode), and restores the checkpoint's weights.
// Inputs: m an open model; x, y prepared shapes (pipeline_shape_prepare with m->cfg).
// Outputs: *A_out (fmap.k, out_features) of x, *B_out of y, malloc'd, row-major;
//          *Fx_out (V_x, out_features), *Fy_out the features themselves when not NULL;
//          *loss_first, *loss_last (may be NULL): the loss at the first and the last step.
// Returns 0 or -1 with err naming the pair; the weights are restored on every path.
int adapt_pair_features(real **A_out, real **B_out, real **Fx_out, real **Fy_out, double *loss_first, double *loss_last, PipelineModel *m,
                        const ShapeData *x, const ShapeData *y, const AdaptParams *p, DfmError *err);

#endif
