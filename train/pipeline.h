// The pieces dfm train, dfm eval and dfm match --model share: the model built from the
// config, a shape prepared for the network (operators, DiffusionNet context, input features,
// the mass-weighted basis of the FM layer), the forward from a shape to its spectral
// descriptors A = Φᵀ M F (k, P), the point map of a pair, and a trained model opened from a
// checkpoint for inference.
#ifndef DFM_TRAIN_PIPELINE_H
#define DFM_TRAIN_PIPELINE_H

#include "autograd/adam.h"
#include "autograd/graph.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/ops/wtfm_layer.h"
#include "fmap/pointmap.h"
#include "fmap/zoomout.h"
#include "geom/descriptors.h"
#include "nn/diffusion_net.h"
#include "train/config.h"
#include "train/dataset.h"
#include "train/loss_terms.h"
#include "train/step_cache.h"

// Network configuration and input width from a DfmConfig.
DiffusionNetConfig pipeline_net_config(const DfmConfig *cfg);
int pipeline_input_channels(const DfmConfig *cfg);
FmapLayerOptions pipeline_fmap_options(const DfmConfig *cfg);

// The FM layer of cfg->fmap.layer: fmap_layer (geomfmaps) or wtfm_layer (wtfm, with
// fmap.wtfm_scales and fmap.wtfm_solve; fmap.mu and fmap.mask are the regulariser of both).
// Inputs: a (k, P) of x, b (k, P) of y, their eigenvalues. Output: C_xy (k, k), or NULL with g->err.
Tensor *pipeline_fmap_layer(Graph *g, const DfmConfig *cfg, Tensor *a, Tensor *b, const double *evals_x,
                            const double *evals_y);
// The same layer with the regularisation weight mu instead of fmap.mu (eval.fmap_mu at inference).
Tensor *pipeline_fmap_layer_mu(Graph *g, const DfmConfig *cfg, double mu, Tensor *a, Tensor *b, const double *evals_x,
                               const double *evals_y);

// A shape prepared for the network. What each array is, and why some values are held twice:
//   ops          double, K = model.k_eig. Not a copy: a shallow view of the dataset's
//                Shape.ops when it keeps them in memory (ops_owned false), else fetched from
//                the provider for this use (ops_owned true; then only its spectrum is kept:
//                mass, evals, evecs; L, frames and gradients are freed once ctx holds them).
//                Read in double by everything after the network: the FM layer (evals), point
//                maps, ZoomOut, C_gt and the losses (pipeline_basis, an FmapBasis view),
//                HKS/WKS inputs, the orientation operators.
//   ctx          real (float in training), DiffusionNet's own copies of mass, evals, evecs,
//                diag(M) Φ and the gradients (nn/shape_ctx.h): the network computes in real,
//                the maps after it in double, so the eigenvectors exist in both precisions.
//   evecs_mass_k real (V, k): the first k = fmap.k columns of ctx.evecs_mass (the same
//                values), packed contiguously because they are the constant (V, k) operand of
//                the projection GEMM A = (diag(M) Φ_k)ᵀ F, and ctx.evecs_mass has rows of K.
typedef struct ShapeData {
    int index;           // in the dataset
    const Shape *shape;
    Operators ops;       // K = model.k_eig eigenpairs (see above)
    bool ops_owned;      // fetched from the provider for this use (release it)
    ShapeCtx ctx;        // real-typed operators for DiffusionNet
    real *input;         // (V, c_in) input features before augmentation
    bool input_owned;    // false: borrowed from a StepCache
    int c_in;
    real *evecs_mass_k;  // (V, k) first k columns of diag(M) Φ, for A = Φᵀ M F
    int k;               // fmap.k
    const double *orient;  // (n_orient, k, k) orientation operators (loss.w_orient > 0), not owned;
    int n_orient;          // set by the caller from pipeline_orientation_operators
} ShapeData;

// Prepares shape i (its mesh must be loaded). With a cache (not NULL) the input features are
// taken from it, or computed and stored there the first time (then borrowed by sd).
// Returns 0 or -1 with err.
int pipeline_shape_prepare(ShapeData *sd, const Dataset *ds, int i, const DfmConfig *cfg, const OpsProvider *prov,
                           StepCache *cache, DfmError *err);
void pipeline_shape_release(ShapeData *sd, const OpsProvider *prov);

// The orientation operators of a prepared shape for the loss.w_orient term: O_f =
// Φᵀ M ⟨n × ∇f, ∇ ·⟩ Φ (fmap_orientation_operators, axiomatic.h) of PIPELINE_N_ORIENT fixed
// WKS descriptors (pyFM's set, geom_wks_subsampled: every 5th of 100 energies, over the first
// fmap.k eigenpairs, or as loss.orient_wks says (CfgOrientWks); each scaled to unit mass-weighted
// L2 norm), made exactly antisymmetric and
// scaled to unit Frobenius norm. They
// change sign under an orientation-reversing (mirror) map, so Σ_f ‖C O^x_f − O^y_f C‖² is
// small for a map that keeps left and right and large for a flipped one (Ren et al. 2018).
// Outputs: *ops_out malloc'd (PIPELINE_N_ORIENT, k, k). Returns 0 or -1 with err.
#define PIPELINE_N_ORIENT (GEOM_WKS_PYFM_ENERGIES / GEOM_WKS_PYFM_STEP)
int pipeline_orientation_operators(double **ops_out, const ShapeData *sd, int orient_wks, DfmError *err);

// The spectral basis view used by point maps and ZoomOut.
FmapBasis pipeline_basis(const ShapeData *sd);

// Network forward on one shape: x = input (rotated by R (3, 3) row-major when R is not
// NULL and the input is xyz), F = net(x) (V, P), A = Φ_kᵀ M F (k, P).
// Outputs: *feat_out = F (may be NULL). Returns A, or NULL with g->err set.
Tensor *pipeline_forward(Graph *g, DiffusionNet *net, const ShapeData *sd, const double *R, Tensor **feat_out);

// What a loss term (loss_terms.h) may use: the forward of one training step on (x → y).
typedef struct LossTermInputs {
    Graph *g;
    const DfmConfig *cfg;
    const ShapeData *x, *y;
    Tensor *cxy, *cyx;  // (k, k) C_x→y and C_y→x; cyx NULL when only one direction is computed
    Tensor *fx, *fy;    // (V_x, P), (V_y, P) network features
    Rng *data_rng;      // the terms' random draws (descriptor subsample, coupling vertex samples)
    StepCache *cache;   // per-pair values kept across steps (ground-truth maps), or NULL
} LossTermInputs;

// The loss of one step: the weighted total, each term's unweighted value (0 when the term is
// off) and the time of the forward (both shapes, FM layer, loss) and of the backward + Adam
// update.
typedef struct PipelineStep {
    double total;
    double term[LOSS_N_TERMS];  // indexed by LossTermId
    double fwd_ms, bwd_ms;
} PipelineStep;

// The gradient of one pair's loss (x → y), added to the parameters' gradients (net->params
// grads; zero them first for the pair's own gradient): random rotations (xyz input with
// train.augment), both shapes' forward, the FM layer (both directions for the unsupervised loss
// or fmap.both_directions), the sum of the active LOSS_TERMS in table order, backward. No
// update. data_rng and the dropout RNG (g->rng) draw as in pipeline_train_step.
// Outputs: res (the loss and its terms, fwd_ms, bwd_ms = the backward alone).
// Returns 0 or -1 with err (naming the pair; a non-finite loss is an error).
int pipeline_pair_gradient(Graph *g, DiffusionNet *net, const DfmConfig *cfg, const ShapeData *x, const ShapeData *y,
                           StepCache *cache, Rng *data_rng, PipelineStep *res, DfmError *err);

// One training step on the pair (x → y), with dropout as g->training says (on after graph_init;
// test-time adaptation turns it off): random rotations (xyz input with
// train.augment), both shapes' forward, the FM layer (both directions for the
// unsupervised loss or fmap.both_directions), the sum of the active LOSS_TERMS in table
// order, backward, one Adam update, gradients zeroed. data_rng draws the rotations, then
// the terms' samples in table order (descriptor subsample, coupling vertices). cache (may be
// NULL) keeps the ground-truth maps of the supervised term across steps.
// Returns 0 or -1 with err (naming the pair).
int pipeline_train_step(Graph *g, DiffusionNet *net, Adam *opt, const DfmConfig *cfg, const ShapeData *x,
                        const ShapeData *y, StepCache *cache, Rng *data_rng, PipelineStep *res, DfmError *err);

// The point map src → tgt of a pair. With eval.pointmap: fmap (the default), from the
// spectral descriptors A (of src) and B (of tgt), both (k, P) row-major: the FM layer gives
// C_tgt→src (k, k), the point map sends each src vertex to the tgt vertex whose row of
// Φ_tgt C_tgt→srcᵀ is nearest to its row of Φ_src (pointmap.h); with k1 > 0, ZoomOut from the
// top-left k0 block up to k1. The layer is solved with eval.fmap_mu when that is set (else
// fmap.mu); with eval.fmap_symmetric, C_tgt→src is the mean of the layer's C_tgt→src and the
// transpose of its C_src→tgt. With eval.pointmap: features, from the features Fx (V_src, P) and
// Fy (V_tgt, P) (pipeline_pointmap_from_features); ZoomOut then starts from the k0 × k0
// functional map of that point map.
// Inputs: Fx, Fy may be NULL with eval.pointmap: fmap.
// Outputs: p2p_xy (V_src) vertex ids of tgt; c_yx (kc, kc) row-major, the final C_tgt→src
//          (kc = k1 with ZoomOut, else fmap.k), caller-allocated, or NULL.
// Returns 0 or -1 with err (naming the pair).
int pipeline_pair_pointmap(int *p2p_xy, double *c_yx, Graph *g, const ShapeData *src, const ShapeData *tgt,
                           const real *A, const real *B, const real *Fx, const real *Fy, int P,
                           const DfmConfig *cfg, int k0, int k1, DfmError *err);

// Adam's settings from the config's optim block (type, lr, betas, eps, weight decay, schedule)
// for a run of total_steps updates (the cosine schedule's length).
AdamConfig pipeline_adam_config(const DfmConfig *cfg, long total_steps);

// Checks a ZoomOut range k0:k1 against a model's config (k0 = k1 = 0: no ZoomOut): it must
// start at or below fmap.k and end at or below model.k_eig. Returns 0 or -1 with err.
int pipeline_zoomout_check(const DfmConfig *cfg, int k0, int k1, DfmError *err);

// The config stored in a checkpoint, parsed over the defaults as it was trained (no eval.fmap_k
// applied: pipeline_inference_config does that). Returns 0, or -1 with err naming the file.
int pipeline_checkpoint_config(DfmConfig *cfg, const char *ckpt, DfmError *err);

// Starts a network from a trained checkpoint's weights (train.init: fine-tuning, or a larger
// functional map trained from a smaller one's network). The checkpoint's stored model section
// must equal cfg's, dropout aside (the same inputs, the same shapes: a WKS network is not an
// HKS one even when the tensors' shapes agree); the optimiser starts afresh.
// Inputs: net built from cfg (diffusion_net_init); path the checkpoint.
// Returns 0 with net's weights replaced, or -1 with err naming the file and the first key
// that differs.
int pipeline_net_init_from(DiffusionNet *net, const DfmConfig *cfg, const char *path, DfmError *err);

// ---- a trained model for inference (dfm eval, dfm match --model) ----

// The config stored in a checkpoint, the network with its weights and an evaluation-mode
// graph (no dropout, nothing recorded).
typedef struct PipelineModel {
    DfmConfig cfg;
    DiffusionNet net;
    Graph g;
} PipelineModel;

// Reads the checkpoint's config, builds the network and loads the weights. Sets the OpenMP
// and OpenBLAS thread counts to the run's train.threads when it is set (features are
// bit-exact per thread count only). m->cfg is the inference config (pipeline_inference_config).
// Returns 0, or -1 with err naming the file (m is then safe to free).
int pipeline_model_open(PipelineModel *m, const char *ckpt, DfmError *err);

// The config a trained network is used with: fmap.k = eval.fmap_k when that is set. The FM
// layer's C is a least-squares solve from the spectral descriptors A = Φ_kᵀ M F of features
// that do not depend on k, so the same network gives a map of any size up to model.k_eig;
// larger maps keep more detail (the floor of a point map read off C: bench/run fmap_floor).
// Returns 0, or -1 with err (name: the config's name in the message) when the result is not a
// valid config.
int pipeline_inference_config(DfmConfig *cfg, const char *name, DfmError *err);

// Solves the model's maps at k (dfm eval / match --fmap-k): 2 <= k <= model.k_eig. Returns 0 or
// -1 with err.
int pipeline_model_set_fmap_k(PipelineModel *m, int k, DfmError *err);
// Sets how the model's point map is solved (dfm eval / match --fmap-mu, --fmap-symmetric):
// mu >= 0 sets eval.fmap_mu (-1: unchanged), symmetric 0 or 1 sets eval.fmap_symmetric (-1:
// unchanged). Returns 0 or -1 with err when the result is not a valid config.
int pipeline_model_set_fmap_solve(PipelineModel *m, double mu, int symmetric, DfmError *err);
void pipeline_model_free(PipelineModel *m);

// The spectral descriptors A = Φ_kᵀ M F (fmap.k, model.out_features) of a prepared shape and,
// when F_out is not NULL, the features F (V, model.out_features) themselves.
// Outputs: *A_out (and *F_out) malloc'd, row-major. Returns 0 or -1 with err naming the shape.
int pipeline_model_features(real **A_out, real **F_out, PipelineModel *m, const ShapeData *sd, DfmError *err);

// The point map x → y from the features alone (as ULRSSM's inference, Cao et al. 2023): each
// vertex of x to the vertex of y with the most cosine-similar feature (exact nearest neighbour of
// the unit rows, nn_search.h; ties: smallest index).
// Inputs: Fx (nx, P), Fy (ny, P) row-major. Outputs: p2p (nx) vertices of y. Returns 0 or -1 with err.
int pipeline_pointmap_from_features(int *p2p, const real *Fx, int nx, const real *Fy, int ny, int P, DfmError *err);

#endif
