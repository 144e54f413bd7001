// Validation during training: the mean geodesic error ×100 of the network on the validation
// pairs (dataset_val_pairs), computed as dfm eval computes it without refinement: each shape's
// spectral descriptors in evaluation mode (no dropout), the FM layer C_tgt→src, the point map
// src → tgt by nearest neighbours (pipeline_pair_pointmap), the geodesic error of each ground-
// truth point, the pair means averaged in (target, source) order by fmap_eval_summarize. The
// same checkpoint gives the same number under `dfm eval CHECKPOINT --val` (both at eval.fmap_k
// when the config sets it).
//
// Computed once (validation_init): the shapes' operators, inputs and bases (ShapeData) and
// the geodesic table of each target shape from its ground-truth vertices, (distinct gt
// vertices, V) floats: about 70 MB per FAUST_r shape, 47 MB per SMAL_r shape, kept for the run.
// Each validation_run: one forward per shape, one FM solve and point map per pair.
// Evaluation mode draws no random numbers and the parameters are restored after the forward
// (which clamps the diffusion times in place), so validating does not change the training: a
// run with validation trains exactly as one without it on the same training shapes (tested).
#ifndef DFM_TRAIN_VALIDATION_H
#define DFM_TRAIN_VALIDATION_H

#include <stdio.h>

#include "fmap/eval.h"
#include "train/pipeline.h"

typedef struct Validation {
    DfmConfig cfg;       // the run's config as the network is used (pipeline_inference_config)
    const Dataset *ds;
    int *pairs;          // (n_pairs, 2) (src, tgt) shape indices
    int n_pairs;
    int *shapes;         // (n_shapes) the distinct shapes of the pairs
    int n_shapes;
    ShapeData *sd;       // (ds->n) prepared, for the shapes in `shapes`
    FmapGeoTable *tab;   // (ds->n) for the target shapes
    real **feat;         // (ds->n) spectral descriptors A (k, P) of the last run
    real **full;         // (ds->n) features F (V, P) of the last run (eval.pointmap: features)
    FmapPairResult *res; // (n_pairs) the last run's pair errors
    double table_mb;     // memory of the geodesic tables
} Validation;

// Loads the validation shapes of ds (dataset_split_validation done; their ground truth is
// required), prepares them and builds the tables; progress lines go to log (NULL: silent).
// Returns 0 or -1 with err.
int validation_init(Validation *v, Dataset *ds, const DfmConfig *cfg, const OpsProvider *prov, FILE *log,
                    DfmError *err);

// The mean error ×100 of net on the validation pairs. g: any graph (reset, used in evaluation
// mode, its training and record flags restored). Returns 0 or -1 with err.
int validation_run(Validation *v, Graph *g, DiffusionNet *net, double *mean_x100, DfmError *err);

void validation_free(Validation *v, const OpsProvider *prov);

#endif
