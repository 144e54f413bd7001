// One optimiser step of dfm train on train.batch pairs (issue 15), in one process or split
// over the ranks of an MPI run (dist.h), with the same result bit for bit whatever the split.
//
// Pairs: step s takes the pairs p = s·B .. s·B + B - 1 (B = train.batch) of the run's pair
// sequence, where pair p is entry p mod n_pairs of the order of epoch p / n_pairs
// (train_epoch_pairs, a function of the seed and the epoch alone). With B = 1 step s trains
// pair s, as before batches existed; E epochs take ceil(E·n_pairs / B) steps.
// Slots: the B pairs of a step are slots 0..B-1, split into contiguous blocks in rank order
// (dist_block_lo): a fixed assignment, whatever the ranks' speeds.
// Random draws: with B = 1 the pair draws its rotations and samples from the data RNG and its
// dropout masks from the graph's RNG, as pipeline_train_step (so train.batch = 1 trains exactly
// as before). With B > 1, B seeds are drawn from the data RNG in slot order at the start of the
// step (on every rank alike); slot b draws its rotations and samples from a stream seeded with
// seed b and its dropout masks from a second stream of seed b, and the graph's RNG is left as it
// was. So a slot's draws depend on neither the rank that computes it nor the other slots.
// Gradients: each slot's gradient is computed alone (the parameter grads zeroed before it) and
// kept; rank 0 adds them in slot order, g = ((g_0 + g_1) + g_2) + ..., divides by B (the
// gradient of the mean loss) and broadcasts g; every rank then takes the same Adam step. Adding
// each pair's backward straight into the parameter grads would round differently from this sum
// of separately computed gradients, and so differ from any split over ranks. No MPI_Allreduce:
// its summation order is unspecified.
// Memory: one pair's graph at a time; this rank's slot gradients (its slots × n_params floats),
// the sum (n_params floats) and on rank 0 one received slot (n_params floats).
// Messages per step: each slot of a rank > 0 goes to rank 0 (4·n_params bytes of gradient and
// 8·(1 + LOSS_N_TERMS) bytes of loss), then rank 0 broadcasts the sum (4·n_params bytes).
#ifndef DFM_TRAIN_TRAIN_BATCH_H
#define DFM_TRAIN_TRAIN_BATCH_H

#include "autograd/adam.h"
#include "autograd/graph.h"
#include "nn/diffusion_net.h"
#include "train/config.h"
#include "train/dataset.h"
#include "train/dist.h"
#include "train/pipeline.h"
#include "train/step_cache.h"

typedef struct TrainBatch {
    // Set by the caller before train_batch_init (not owned):
    const Dataset *ds;
    const DfmConfig *cfg;
    const OpsProvider *prov;
    StepCache *cache;
    ShapeData *kept;   // (ds->n) the prepared training shapes, or NULL: each pair prepared per step
    double **orient;   // (ds->n) orientation operators of the loss.w_orient term, or NULL
    const Dist *dist;
    // Filled by train_batch_init (owned):
    int batch;            // train.batch
    int n_pairs;          // ordered training pairs per epoch
    long epoch;           // the epoch of `pairs` (-1: none yet)
    int *pairs;           // (n_pairs, 2) the pair order of `epoch`
    size_t n_params;      // scalars of all parameters
    int slot_lo, slot_hi; // this rank's slots
    real *slot_grad;      // (slot_hi - slot_lo, n_params) this rank's slot gradients
    double *slot_loss;    // (slot_hi - slot_lo, 1 + LOSS_N_TERMS) each slot's total, then its terms
    real *sum;            // (n_params) the step's gradient
    real *recv;           // (n_params) rank 0: a slot received from another rank
    uint64_t *seeds;      // (batch) the slots' seeds of this step
} TrainBatch;

// The training pairs of one epoch, (n, 2) malloc'd in *pairs: a function of the seed and the
// epoch only (dataset_train_pairs shuffled by an RNG seeded from both). Returns 0 or -1 with err.
int train_epoch_pairs(const Dataset *ds, uint64_t seed, long epoch, int **pairs, int *n, DfmError *err);

// Optimiser steps of a run over n_pairs ordered pairs per epoch: train.steps, or with train.epochs
// ceil(epochs · n_pairs / train.batch).
long train_batch_total_steps(const DfmConfig *cfg, int n_pairs);

// Allocates the buffers for the parameters ps (tb's inputs set). Returns 0 or -1 with err.
int train_batch_init(TrainBatch *tb, const ParamSet *ps, DfmError *err);
void train_batch_free(TrainBatch *tb);

// Step `step` (0-based) as described above: this rank's slots, the reduction, one Adam update
// (the same on every rank), parameter grads zeroed. data_rng: the run's data RNG (the same state
// on every rank with B > 1). Outputs: res (on rank 0: the mean loss and terms; fwd_ms, bwd_ms:
// this rank's forward and backward + reduction + update times). Returns 0 or -1 with err (naming
// the pair, or the update's refusal of a non-finite gradient).
int train_batch_step(TrainBatch *tb, Graph *g, DiffusionNet *net, Adam *opt, long step, Rng *data_rng,
                     PipelineStep *res, DfmError *err);

#endif
