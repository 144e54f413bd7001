// The training/evaluation configuration: a YAML file read with libcyaml under a schema
// of ours, plus `--set section.key=value` overrides.
//
// Every key has a default (config_defaults), so a file sets only what it changes; but a file
// that sets nothing (empty, or only comments) is refused as the wrong or a truncated file.
// YAML syntax errors name the file, line and column (1-based) of the offending character.
// Unknown keys, wrong types and out-of-range values are errors naming the file, the
// line and what is allowed. Values are typed and range-checked by one field table
// (config.c), shared by the YAML loader, --set and the printer, so the three can never
// disagree about a key.
//
// Layout of a config file (every section and key optional):
//   data:   dir, train_list, test_list, cache_dir, val_list, val_last
//   model:  width, n_blocks, mlp_hidden, dropout, out_features, k_eig, input, n_descr
//   fmap:   k, mu, mask, both_directions, layer, wtfm_scales, wtfm_solve
//   loss:   type, then per term of LOSS_TERMS (loss_terms.h) its weight and parameters:
//           w_bij, w_orth, w_lap, w_pre, sub_pre, w_sup, w_couple, tau, couple_samples, w_orient,
//           orient_wks, w_sinkhorn, sinkhorn_eps, sinkhorn_iters, sinkhorn_samples, sinkhorn_sampling
//   optim:  type, lr, beta1, beta2, eps, weight_decay, schedule, step_size, gamma, min_lr
//   train:  steps, epochs, batch, checkpoint_every, seed, threads, log_every, out_dir, augment,
//           augment_axis, init
//   eval:   zoomout ("K0:K1" or ""), every, val_pairs
// config_to_yaml prints every key, except the validation keys (data.val_list, data.val_last,
// eval.every, eval.val_pairs) while they are at their defaults (no validation), train.init while
// it is "" and train.batch while it is 1 (so configs and checkpoints from before these keys
// read as they did).
#ifndef DFM_TRAIN_CONFIG_H
#define DFM_TRAIN_CONFIG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "train/loss_terms.h"

#define DFM_CFG_STR 512  // maximum length of a path or string value, with the NUL

typedef enum CfgInput { CFG_INPUT_XYZ, CFG_INPUT_HKS, CFG_INPUT_WKS } CfgInput;
typedef enum CfgMask { CFG_MASK_LAPLACIAN, CFG_MASK_RESOLVENT } CfgMask;
typedef enum CfgLayer { CFG_LAYER_GEOMFMAPS, CFG_LAYER_WTFM } CfgLayer;
// Where the point map of a pair comes from: the functional map (nearest neighbours in the
// spectral embedding, pointmap.h) or the features themselves (cosine nearest neighbours).
typedef enum CfgPointmap { CFG_POINTMAP_FMAP, CFG_POINTMAP_FEATURES } CfgPointmap;
// Which eigenvector entries the orientation term's fixed WKS descriptors read (loss.orient_wks):
// the first fmap.k eigenpairs (first_k, the default), or `strided`: rows read with a stride of
// fmap.k although they hold model.k_eig entries, the bug configs/faust_r_unsupervised.yaml and
// configs/smal_r_unsupervised.yaml were trained with (kept so they still reproduce; the same
// when model.k_eig = fmap.k).
typedef enum CfgOrientWks { CFG_ORIENT_WKS_FIRST_K, CFG_ORIENT_WKS_STRIDED } CfgOrientWks;
// How the Sinkhorn term draws its vertex samples (loss.sinkhorn_sampling): uniformly over the
// vertices (vertex, the WTFM authors' way and the default), or with probability proportional to
// the vertex areas (area: the same measure on any triangulation, sinkhorn_loss.h).
typedef enum CfgSampling { CFG_SAMPLING_VERTEX, CFG_SAMPLING_AREA } CfgSampling;
typedef enum CfgWtfmSolve { CFG_WTFM_SOLVE_PAPER, CFG_WTFM_SOLVE_LSTSQ } CfgWtfmSolve;
typedef enum CfgAxis { CFG_AXIS_ANY, CFG_AXIS_X, CFG_AXIS_Y, CFG_AXIS_Z } CfgAxis;
typedef enum CfgLoss { CFG_LOSS_UNSUPERVISED, CFG_LOSS_SUPERVISED } CfgLoss;
typedef enum CfgOptim { CFG_OPTIM_ADAM, CFG_OPTIM_ADAMW } CfgOptim;
typedef enum CfgSchedule { CFG_SCHED_CONSTANT, CFG_SCHED_STEP, CFG_SCHED_COSINE } CfgSchedule;

typedef struct DfmConfig {
    struct {
        char dir[DFM_CFG_STR];         // dataset directory ("demo": generate the demo data)
        char train_list[DFM_CFG_STR];  // names file, relative to dir ("train.txt")
        char test_list[DFM_CFG_STR];   // names file, relative to dir ("test.txt")
        char cache_dir[DFM_CFG_STR];   // operator cache ("" = the op cache default)
        char val_list[DFM_CFG_STR];    // validation shapes: a names file relative to dir ("" = none), or
        int val_last;                  // the last val_last shapes of train_list (0 = none); either way
                                       // they are taken out of the training shapes
    } data;
    struct {
        int width;         // C_width (128)
        int n_blocks;      // (4)
        int mlp_hidden;    // hidden width of each block's MLP (128)
        double dropout;    // in [0, 1) (0.5)
        int out_features;  // P (128)
        int k_eig;         // K eigenpairs for diffusion (128)
        int input;         // CfgInput (xyz)
        int n_descr;       // HKS/WKS scales (16)
    } model;
    struct {
        int k;                 // eigenpairs in the functional map (30)
        double mu;             // mask weight (1e-3)
        int mask;              // CfgMask
        bool both_directions;  // compute C_yx too (true)
        int layer;             // CfgLayer: geomfmaps (fmap_layer.h, the default) or wtfm (wtfm_layer.h)
        int wtfm_scales;       // wtfm: Meyer wavelet scales nf (5; the paper uses 1 on SMAL)
        int wtfm_solve;        // CfgWtfmSolve: paper (Eq. 8) or lstsq (the exact minimiser)
    } fmap;
    struct {
        int type;  // CfgLoss: which family of LOSS_TERMS trains (loss_terms.h)
        double weight[LOSS_N_TERMS];  // indexed by LossTermId; key loss.<LOSS_TERMS[t].weight_key>
        double sub_pre;      // desc: fraction of the descriptors used per step (0.2)
        double tau;          // couple: softmax temperature on normalised features (0.07)
        int couple_samples;  // couple: vertices sampled per shape per step (1000; 0 = all)
        double sinkhorn_eps;   // sinkhorn: entropic temperature relative to the mean squared distance (0.02)
        int sinkhorn_iters;    // sinkhorn: Sinkhorn iterations (10)
        int sinkhorn_samples;  // sinkhorn: vertices sampled per shape per step (500; 0 = all, n_x·n_y memory;
                               // with area sampling 0 draws as many samples as the shape has vertices)
        int sinkhorn_sampling; // sinkhorn: CfgSampling (vertex)
        int orient_wks;        // orient: CfgOrientWks, the descriptors' eigenvector entries (first_k)
    } loss;
    struct {
        int type;  // CfgOptim
        double lr, beta1, beta2, eps, weight_decay;
        int schedule;   // CfgSchedule
        int step_size;  // step schedule: multiply by gamma every step_size steps
        double gamma;
        double min_lr;  // cosine schedule floor
    } optim;
    struct {
        long steps;            // optimiser steps; 0 = use epochs
        int epochs;            // passes over all ordered training pairs; 0 = use steps
        int batch;             // pairs per optimiser step (train_batch.h): gradients summed in slot
                               // order, loss averaged
        int checkpoint_every;  // steps between checkpoints (0 = only at the end)
        uint64_t seed;
        int threads;           // 0 = all cores
        int log_every;         // steps between plain log lines when not on a TTY
        char out_dir[DFM_CFG_STR];  // run directory ("" = runs/<config name>)
        bool augment;          // random rotation per shape per step (xyz input)
        int augment_axis;      // CfgAxis: any (uniform in SO(3)) or about one axis only (the up axis
                               // of upright data keeps "up" and varies the heading)
        char init[DFM_CFG_STR];  // a checkpoint whose weights the network starts from (fine-tuning;
                                 // its model section must match, dropout aside); "" = random
                                 // weights drawn with seed
    } train;
    struct {
        int zoomout_k0, zoomout_k1;  // 0, 0 = no ZoomOut
        int pointmap;    // CfgPointmap: fmap (default) or features; with ZoomOut, its starting map
        int every;       // dfm train: steps between validations (mean geodesic error on the validation
                         // pairs; also at the last step); 0 = none
        int val_pairs;   // validation pairs: all i < j of the validation shapes (0), or this many of
                         // them drawn with train.seed
        int fmap_k;      // the functional map's size at inference (dfm eval, dfm match --model, the
                         // validation of dfm train): the FM layer solved at this k from the same
                         // features; 0 = fmap.k (pipeline_inference_config)
        double fmap_mu;  // the FM layer's regularisation weight when the point map is read off C
                         // (dfm eval, dfm match --model, the validation of dfm train); -1 = fmap.mu.
                         // Training and test-time adaptation keep fmap.mu (pipeline_pair_pointmap)
        bool fmap_symmetric;  // the point map's C_tgt→src is the mean of the layer's C_tgt→src and
                              // the transpose of its C_src→tgt (for an isometry, each other's
                              // adjoint); false: C_tgt→src alone
    } eval;
} DfmConfig;

// Fills every field with its default.
void config_defaults(DfmConfig *cfg);

// Loads a YAML file over the defaults. Returns 0, or -1 with err naming path and line.
int config_load_file(DfmConfig *cfg, const char *path, DfmError *err);
// Same for YAML text in memory; `name` is used in messages (e.g. a checkpoint path).
int config_load_string(DfmConfig *cfg, const char *text, size_t len, const char *name, DfmError *err);

// Applies one override "section.key=value" (typed and range-checked like the file).
int config_set(DfmConfig *cfg, const char *assignment, DfmError *err);

// Checks the relations between fields (e.g. fmap.k <= model.k_eig). Called by the loaders
// and by config_set callers once all overrides are applied.
int config_validate(const DfmConfig *cfg, const char *name, DfmError *err);

// The resolved config as YAML (every key), malloc'd, NUL-terminated; NULL on OOM.
// config_load_string on the result gives back the same config.
char *config_to_yaml(const DfmConfig *cfg);

// The key table, in print order (tests and tools): key i's section, name, and the loss term
// whose parameter it is as written in the table (NULL: none). Returns false past the last key.
bool config_key_at(int i, const char **section, const char **key, const char **term);

// Name tables, for printing.
const char *config_input_name(int v);
const char *config_mask_name(int v);
// eval.pointmap's names ("fmap", "features"); parse returns -1 for another string.
const char *config_pointmap_name(int v);
int config_pointmap_parse(const char *s);
const char *config_layer_name(int v);
const char *config_loss_name(int v);

#endif
