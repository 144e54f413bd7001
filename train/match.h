// Matching two meshes: the engine of `dfm match` (train/cmd_match.c parses the command line
// and writes the outputs) and of libdfm's dfm_match (include/dfm/match.h), so both compute
// the same map from the same meshes.
//
// Two methods. Without a model, the axiomatic pipeline (fmap/axiomatic.h): WKS descriptors →
// functional map (descriptor preservation, Laplacian and descriptor commutativity, optional
// orientation term) → point map → optional ZoomOut, or (mwp) that point map refined by
// multiscale spectral manifold wavelet preservation (fmap/mwp.h). With a model, the learned
// pipeline of dfm eval (train/pipeline.h): operators from the op cache → input features →
// DiffusionNet → FM layer → point map → optional ZoomOut.
// Inputs are mesh files (src, tgt) or meshes in memory (src_mesh, tgt_mesh); either way each
// mesh is validated, centred and scaled to unit area before anything is computed.
#ifndef DFM_TRAIN_MATCH_H
#define DFM_TRAIN_MATCH_H

#include <stdbool.h>

#include "core/error.h"
#include "fmap/axiomatic.h"
#include "fmap/mwp.h"
#include "geom/mesh.h"
#include "train/adapt.h"
#include "train/dataset.h"
#include "train/ops_provider.h"
#include "train/pipeline.h"

typedef struct MatchArgs {
    const char *src, *tgt;  // mesh files; with src_mesh/tgt_mesh only names for messages
    const Mesh *src_mesh, *tgt_mesh;  // meshes in memory (validated), or NULL: read src, tgt
    bool one_file;          // src and tgt are the same file (or the same mesh): prepared once
    const char *model;      // checkpoint, or NULL: axiomatic (unless open_model is set)
    PipelineModel *open_model;  // a model opened by the caller (not owned; pointmap >= 0 sets its
                                // eval.pointmap, fmap_k > 0 its fmap.k, fmap_mu and fmap_symmetric its eval keys, adapt's loss_set its loss
                                // keys: they stay set for later calls), or NULL
    int k, k0, k1, step, n_samples;  // k, k0, k1: -1 = not given
    bool zoom_none;         // --zoomout none
    bool verbose;           // -v
    double w_orient;
    bool axiomatic_opt;     // one of --k --step --samples --orient --method --mwp-* was given
    bool mwp;               // --method mwp
    MwpParams mwp_params;
    const char *cache_dir;  // NULL: default
    bool no_cache;
    bool want_fmap;         // --fmap-out given: fill Matched.c
    AdaptParams adapt;      // --adapt, --adapt-lr (with --model)
    int pointmap;           // --pointmap (with --model); -1: the checkpoint's eval.pointmap
    int fmap_k;             // --fmap-k (with --model): the map's size; 0: the checkpoint's (eval.fmap_k, else fmap.k)
    double fmap_mu;         // --fmap-mu (with --model): eval.fmap_mu; -1: the checkpoint's
    int fmap_symmetric;     // --fmap-symmetric on|off (with --model): 1 or 0; -1: the checkpoint's
} MatchArgs;

// The defaults of dfm match: no model, k = k0 = k1 = -1 (not given), step 5, the axiomatic
// orientation weight, the MWP defaults, the default cache, pointmap -1, no adaptation.
MatchArgs match_args_defaults(void);

// What either method leaves for the common steps (ground truth, output), and what it owns.
typedef struct Matched {
    int *map;                // (V_src) the TGT vertex of each SRC vertex
    double *c;               // (kc, kc) the final C_{tgt→src}
    int kc, k_eig;           // its size, the eigenpairs of both bases
    const Mesh *src, *tgt;   // normalised meshes (the same one for one file)
    AxiomaticShape ax[2];    // axiomatic
    PipelineModel model;     // --model (opened here)
    Dataset ds;
    bool ds_open;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ShapeData sd[2];
    real *feat[2];
    real *full[2];           // features F (V, P) with eval.pointmap: features
} Matched;

// Runs the match a describes. m must be zeroed; free it with matched_free (also on failure).
// Returns 0, or 1 (failure) / 2 (bad arguments) with err set.
int match_run(Matched *m, const MatchArgs *a, DfmError *err);
void matched_free(Matched *m);

#endif
