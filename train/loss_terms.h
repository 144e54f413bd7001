// The loss terms of training, as one table: every place that knows about loss terms (the
// config's loss section, the training step, loss.csv and its read-back on resume, the loss
// plot, the progress line) iterates LOSS_TERMS instead of naming terms.
//
// A term is (name, weight key, default weight, needs ground truth, function). loss.type picks
// the family: `supervised` trains on the terms that need ground truth, `unsupervised` on the
// others; within the family a term is on when its weight is > 0. The training loss is the sum,
// in table order, of weight × term (the multiplication skipped when the weight is 1).
//
// Adding a term: an index in LossTermId, one entry in LOSS_TERMS (loss_terms.c) calling its
// autograd op, and the op's gradient check. The config key `loss.<weight key>`, the loss.csv
// column `<name>` and the progress-line label follow from the entry. Hyper-parameters of a
// term other than its weight (loss.tau, ...) are ordinary config fields (config.c), tagged
// with the term's name so that the printed config lists them after the term's weight.
#ifndef DFM_TRAIN_LOSS_TERMS_H
#define DFM_TRAIN_LOSS_TERMS_H

#include <stdbool.h>

typedef enum LossTermId {
    LOSS_BIJ,     // SURFMNet bijectivity ‖C_xy C_yx − I‖² + ‖C_yx C_xy − I‖²
    LOSS_ORTH,    // SURFMNet orthogonality ‖C_xyᵀ C_xy − I‖² + ‖C_yxᵀ C_yx − I‖²
    LOSS_LAP,     // Laplacian commutativity with the raw eigenvalues
    LOSS_DESC,    // descriptor commutativity of the features (loss.sub_pre of them per step), / k²
    LOSS_SUP,     // supervised ‖C − C_gt‖² (both directions with fmap.both_directions)
    LOSS_COUPLE,  // FM / soft point map of the features (coupling.h; loss.tau, loss.couple_samples)
    LOSS_ORIENT,  // orientation preservation with fixed WKS operators (pipeline_orientation_operators)
    LOSS_SINKHORN,  // the WTFM paper's Sinkhorn alignment of the spectral embeddings (sinkhorn_loss.h;
                    // loss.sinkhorn_eps, sinkhorn_iters, sinkhorn_samples)
    LOSS_N_TERMS
} LossTermId;

struct LossTermInputs;  // train/pipeline.h

typedef struct LossTerm {
    const char *name;        // loss.csv column and progress-line label ("bij")
    const char *weight_key;  // its weight in the config's loss section ("w_bij")
    double default_weight;
    bool needs_gt;           // uses the ground-truth correspondences: a loss.type = supervised term
    // Builds weight × term on in->g; *value = the term's unweighted value, for logging.
    // Returns a (1, 1) tensor, or NULL with in->g->err set.
    struct Tensor *(*build)(const struct LossTermInputs *in, double weight, double *value);
} LossTerm;

extern const LossTerm LOSS_TERMS[LOSS_N_TERMS];

// Whether term t is part of the training loss under loss type `supervised` and weights w
// (LOSS_N_TERMS).
bool loss_term_active(int t, bool supervised, const double *w);

#endif
