// Functional-map losses as autograd ops: the unsupervised penalties of SURFMNet
// (Roufosse, Sharma, Ovsjanikov, "Unsupervised deep learning for structured shape
// matching", ICCV 2019) and the supervised ‖C − C_gt‖² (GeomFmaps).
//
// Each term is one fused op with an analytic backward (computed in double whatever `real`
// is) returning a (1, 1) tensor; fmap_loss_surfmnet combines the weighted terms with
// ag_scale / ag_add and reports each term's value for logging. Squared norms are plain
// sums of squares (not means), as in SURFMNet's FrobeniusLoss for batch size 1.
//
// Maps: C_xy (k, k) takes coefficients on x to coefficients on y (C_xy A_x ≈ A_y) and C_yx
// the other way; both square with the same k.
// Errors (sticky, g->err, NULL returned): shape mismatches, NULL inputs, a NaN/Inf loss.
#ifndef DFM_FMAP_OPS_LOSSES_H
#define DFM_FMAP_OPS_LOSSES_H

#include "autograd/graph.h"
#include "autograd/tensor.h"
#include "core/rng.h"
#include "fmap/pointmap.h"  // FmapBasis
#include "fmap/ops/multiplication_operators.h"  // the operators the descriptor term compares

// Bijectivity: ‖C_xy C_yx − I‖² + ‖C_yx C_xy − I‖². Inputs (k, k) each. -> (1, 1)
extern const OpDesc OP_FMAP_LOSS_BIJECTIVITY;  // each term: its descriptor (op.h), then its function
Tensor *fmap_loss_bijectivity(Graph *g, Tensor *cxy, Tensor *cyx);

// Orthogonality: ‖C_xyᵀC_xy − I‖² + ‖C_yxᵀC_yx − I‖² (cyx may be NULL: the first term only).
extern const OpDesc OP_FMAP_LOSS_ORTHOGONALITY;
Tensor *fmap_loss_orthogonality(Graph *g, Tensor *cxy, Tensor *cyx);

// Laplacian commutativity: ‖C_xy Λ_x − Λ_y C_xy‖² + ‖C_yx Λ_y − Λ_x C_yx‖² (cyx may be NULL),
// = Σ_ij C_ij² (λ^x_j − λ^y_i)² / s² for C_xy (and swapped for C_yx).
// Eigenvalue rescaling: every eigenvalue is divided by s; scale > 0 gives s, scale = 0 picks
// s = max(λ^x_{k−1}, λ^y_{k−1}) (the largest of the k used), so the rescaled spectra lie in
// [0, 1] and the term's size no longer depends on the area normalisation or grows like λ_k²
// with k. (SURFMNet's code uses the raw eigenvalues: pass scale = 1 for that.)
// Inputs: evals_x, evals_y (≥ k each), copied.
extern const OpDesc OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY;
Tensor *fmap_loss_laplacian_commutativity(Graph *g, Tensor *cxy, Tensor *cyx, const double *evals_x,
                                          const double *evals_y, double scale);

// Descriptor commutativity: Σ_n ‖C_xy X_n − Y_n C_xy‖² + ‖C_yx Y_n − X_n C_yx‖² (cyx may be
// NULL: the first sum only). ops_x, ops_y (n·k, k) from fmap_multiplication_operators with
// the same cols on both shapes (descriptor n of x corresponds to descriptor n of y;
// multiplication_operators.h).
extern const OpDesc OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY;
Tensor *fmap_loss_descriptor_commutativity(Graph *g, Tensor *cxy, Tensor *cyx, Tensor *ops_x,
                                           Tensor *ops_y);

// Supervised: ‖C − C_gt‖². c_gt (rows, cols of c) row-major double, copied.
extern const OpDesc OP_FMAP_LOSS_SUPERVISED;
Tensor *fmap_loss_supervised(Graph *g, Tensor *c, const double *c_gt);

// SURFMNet's sub-sampling of descriptors (`sub_pre`): n = max(1, floor(frac · n_total))
// distinct column indices drawn uniformly from [0, n_total) (the PyTorch port takes
// int(P · sub_pre) columns with np.random.choice, i.e. with replacement; without replacement
// is the same in expectation and never wastes a slot on a repeat).
// Outputs: cols (n) caller-allocated with room for n_total. Returns n.
int fmap_sample_descriptors(int *cols, int n_total, double frac, Rng *rng);

// Weights seen in public code: SURFMNet's PyTorch port w_bij = 1e3, w_orth = 1e3, w_lap = 1,
// w_pre = 1e5, sub_pre = 0.2 (with raw eigenvalues); ULRSSM w_bij = w_orth = 1, w_lap = 1e-3.
// Scale caveat: the port's descriptor term, through its FrobeniusLoss on 5-D tensors, sums
// over the descriptors but then *averages* over the k×k entries, i.e. it is 1/k² times the
// plain sum of fmap_loss_descriptor_commutativity. desc_mean_entries = 1 reproduces that (so
// the port's w_pre = 1e5 can be used as is); with 0 the plain sum is weighted (then w_pre = 1e5
// of the port corresponds to w.desc = 1e5 / k², 111 for k = 30). Its other three terms are
// plain sums, as here.
typedef struct SurfmnetWeights {
    double bij, orth, lap, desc;  // a weight of 0 skips the term (not computed)
    double lap_scale;             // eigenvalue scale s of the Laplacian term (0 = auto, see above)
    double sub_pre;               // fraction of descriptor columns used per call, (0, 1]
    int desc_mean_entries;        // 1: descriptor term divided by k² (the port's scale), 0: plain sum
} SurfmnetWeights;

// The SURFMNet PyTorch port's weights and conventions: w_bij = w_orth = 1e3, w_lap = 1,
// w_desc = 1e5 with desc_mean_entries = 1, sub_pre = 0.2, lap_scale = 1 (raw eigenvalues).
SurfmnetWeights fmap_surfmnet_default_weights(void);

// One shape as the Laplacian and descriptor terms need it: its basis (the one view of a
// shape's spectrum, fmap/pointmap.h: evecs (V, ld ≥ k) row-major, mass (V), evals (≥ k)) and
// its features.
typedef struct SurfmnetShape {
    FmapBasis basis;
    Tensor *feat;         // (V, P) descriptors (network features); NULL if w.desc == 0
} SurfmnetShape;

// Unweighted term values and the weighted total, for logging (desc already divided by k² when
// desc_mean_entries is set).
typedef struct SurfmnetTerms {
    double total, bij, orth, lap, desc;
    int n_desc;  // descriptor columns used
} SurfmnetTerms;

// total = w.bij·bij + w.orth·orth + w.lap·lap + w.desc·desc, each as above, from C_xy, C_yx
// (k, k). rng draws the descriptor columns (only used when w.desc > 0 and sub_pre < 1).
// terms may be NULL. Returns the (1, 1) total, or NULL with g->err set (also when every weight
// is 0).
Tensor *fmap_loss_surfmnet(Graph *g, Tensor *cxy, Tensor *cyx, const SurfmnetShape *x,
                           const SurfmnetShape *y, const SurfmnetWeights *w, Rng *rng,
                           SurfmnetTerms *terms);

#endif
