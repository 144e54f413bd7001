// The classic axiomatic functional map (Ovsjanikov, Ben-Chen, Solomon, Butscher, Guibas,
// "Functional maps", SIGGRAPH 2012; the energy as in pyFM and Nogneng & Ovsjanikov,
// "Informative descriptor preservation via commutativity for shape matching", EG 2017),
// with an optional orientation-preserving term (Ren, Poulenard, Wonka, Ovsjanikov,
// "Continuous and orientation-preserving correspondences via functional maps",
// SIGGRAPH Asia 2018).
//
// For descriptors F_x (V_x, P), F_y (V_y, P) (each column scaled to unit L2 norm on its
// surface, √(Σ_v M_v f_v²) = 1) with spectral coefficients A = Φ_xᵀ M_x F_x, B = Φ_yᵀ M_y F_y
// (k, P), C_xy (k, k) minimises
//   E(C) = w_descr ‖C A − B‖²
//        + w_lap   Σ_ij C_ij² D_ij,  D_ij = (λ^y_i − λ^x_j)², D scaled to Σ_ij D_ij = 1
//        + w_dcomm Σ_f ‖C X_f − Y_f C‖²,  X_f = Φ_xᵀ M_x diag(f) Φ_x  (multiplication operators)
//        + w_orient Σ_f ‖C O^x_f − O^y_f C‖²,  O_f = Φᵀ M ⟨n × ∇f, ∇ ·⟩ Φ  (orientation operators)
// The minimiser solves one SPD system: k independent k×k row systems when only the first two
// terms are on, one k²×k² system (Cholesky) otherwise. A ridge of 1e-10·trace keeps
// it definite when P < k.
//
// The operator O_f of a descriptor f applies g ↦ ⟨n × ∇f, ∇g⟩ face by face (per-face
// gradients of the piecewise-linear f and g), then integrates
// against Φ with the face areas. It changes sign under an orientation-reversing map, so
// the term penalises the left-right flips that symmetric shapes invite. It needs the meshes
// (counter-clockwise faces seen from outside, consistently on both shapes).
#ifndef DFM_FMAP_AXIOMATIC_H
#define DFM_FMAP_AXIOMATIC_H

#include "core/error.h"
#include "fmap/pointmap.h"
#include "fmap/zoomout.h"
#include "geom/mesh.h"
#include "geom/op_cache.h"
#include "geom/operators.h"

typedef struct AxiomaticParams {
    int k;            // size of C (k ≤ the eigenpairs of both bases)
    double w_descr;   // descriptor preservation
    double w_lap;     // Laplacian commutativity (eigenvalue mask)
    double w_dcomm;   // descriptor commutativity (0 = off)
    double w_orient;  // orientation preservation (0 = off; needs the meshes). Relative, as in
                      // pyFM: the term's weight is w_orient · E_other(I) / E_orient(I), the
                      // ratio of the other terms' energy to its own at C = I.
    int zoomout_lstsq;  // fmap_axiomatic_match: ZoomOut fits C by least squares (as pyFM) instead
                        // of the M-orthogonal projection Φ_yᵀM_y
} AxiomaticParams;

// Defaults: pyFM's fit weights (w_descr 0.1, w_lap 1e-3, w_dcomm 1, k = 35) plus the
// orientation term at w_orient = 1 (see README "Axiomatic baseline"; 0 gives the classic energy).
AxiomaticParams fmap_axiomatic_defaults(void);

// Inputs:  x, y bases (mass and evals required, ld ≥ k); descr_x (V_x, p), descr_y (V_y, p)
//          row-major, the same p descriptors on both shapes; mesh_x, mesh_y the meshes the
//          bases were built on (only read when w_orient > 0; may be NULL otherwise).
// Outputs: c_xy (k, k) row-major: C_xy A_x ≈ A_y.
// Returns 0, or -1 with err set (bad parameters, system not positive definite, memory).
int fmap_axiomatic_fit(double *c_xy, const FmapBasis *x, const FmapBasis *y, const double *descr_x,
                       const double *descr_y, int p, const Mesh *mesh_x, const Mesh *mesh_y,
                       const AxiomaticParams *params, DfmError *err);

// What the energy needs from one shape, independent of the other: computed once per shape
// (and reused for every pair it is part of), or built inside fmap_axiomatic_fit.
typedef struct AxiomaticOps {
    int k, p;        // size of the map, descriptors
    double *a;       // (k, p) Φᵀ M F of the normalised descriptors
    double *mult;    // (p, k, k) multiplication operators, made exactly symmetric
    double *orient;  // (p, k, k) orientation operators, exactly antisymmetric; NULL without a mesh
} AxiomaticOps;

// Inputs: basis b (mass required, ld ≥ k); descr (V, p); m the mesh for the orientation
// operators, or NULL to skip them. Outputs: ops allocated (free with fmap_axiomatic_ops_free).
int fmap_axiomatic_ops_build(AxiomaticOps *ops, const FmapBasis *b, const double *descr, int p, int k,
                             const Mesh *m, DfmError *err);
void fmap_axiomatic_ops_free(AxiomaticOps *ops);

// The fit from precomputed operators (ox of x, oy of y, both with k = params->k).
int fmap_axiomatic_fit_ops(double *c_xy, const FmapBasis *x, const FmapBasis *y, const AxiomaticOps *ox,
                           const AxiomaticOps *oy, const AxiomaticParams *params, DfmError *err);

// The orientation operator of each descriptor column on one shape (exposed for tests).
// Inputs:  basis b (ld ≥ k), mesh m (b->nv vertices), descr (V, p).
// Outputs: ops (p, k, k): ops[f] = Φᵀ M ⟨n × ∇f, ∇ ·⟩ Φ as described above.
int fmap_orientation_operators(double *ops, const FmapBasis *b, const Mesh *m, const double *descr,
                               int p, int k, DfmError *err);

// ---- the whole pipeline on mesh files (axiomatic_shape.c) ----

// What is precomputed once per shape.
typedef struct AxiomaticShapeParams {
    int k_eig;       // eigenpairs computed (≥ the FM size and the ZoomOut k_final)
    int n_wks;       // WKS energies (pyFM: 100)
    int wks_k;       // eigenpairs the WKS uses (pyFM: the FM size)
    int descr_step;  // keep every descr_step-th WKS energy (pyFM subsample_step: 5)
    int ops_k;       // > 0: also precompute the FM operators (AxiomaticOps) at this k
    int nn_clusters; // clusters of the vertices in Φ[:, :k_eig] for ZoomOut's warm search, built
                     // once per shape in linear time (nn_cells.h; 0: V/20; < 0: none, then
                     // ZoomOut builds its own per run)
    const OpCacheConfig *cache;  // NULL (or enabled = 0): L, M and the eigenpairs are built here;
                     // else taken from the operator cache (geom/op_cache.h) at K = k_eig, or built
                     // there (with the frames and gradients) and stored. Same numbers either way:
                     // both are geom_shape_operators (geom/shape_prepare.h), as dfm train's.
} AxiomaticShapeParams;

AxiomaticShapeParams fmap_axiomatic_shape_defaults(void);

// Time of one step: wall clock and process CPU (all threads), ms.
typedef struct AxiomaticStageTime {
    double wall_ms, cpu_ms;
} AxiomaticStageTime;

// Each step of a shape's preparation (zero for steps not run).
typedef struct AxiomaticShapeTimes {
    AxiomaticStageTime read;       // mesh file read, validated and normalised (geom_shape_read)
    AxiomaticStageTime laplacian;  // cotan Laplacian and lumped mass
    AxiomaticStageTime eigs;       // the K eigenpairs
    AxiomaticStageTime cache;      // with the operator cache instead of the two above: the load
                                   // (hit), or the build with frames and gradients and the write (miss)
    AxiomaticStageTime descr;      // WKS descriptors
    AxiomaticStageTime fm_ops;     // FM operators (ops_k > 0)
    AxiomaticStageTime clusters;   // warm-search clusters (nn_clusters ≥ 0)
} AxiomaticShapeTimes;

// One shape: its normalised mesh, spectrum and descriptors. The mesh and its operators come
// from geom/shape_prepare.h, the path dfm train's shapes take (the same bytes, the same cache
// files); fmap_axiomatic_basis is the FmapBasis view of ops.
typedef struct AxiomaticShape {
    Mesh mesh;          // read, validated, centred and scaled to unit area
    Operators ops;      // the spectrum at K = k_eig (OPERATORS_SPECTRUM): ops.nv = V, ops.k = K,
                        // mass (V), evals (K) ascending, evecs (V, K) row-major M-orthonormal;
                        // L, frames and gradients not kept
    int p;              // descriptors kept
    double *descr;      // (V, p) WKS
    AxiomaticOps fm_ops;  // FM operators at k = ops_k (zeroed when ops_k = 0)
    FmapNNClusters clusters;  // of the vertices, for ZoomOut on this shape as target (zeroed if none)
    double ms_total;    // time to prepare (read + Laplacian + eigs + WKS [+ operators]), ms
    AxiomaticShapeTimes times;  // the same by step
    int cache_status;   // OpCacheStatus of the operators (OP_CACHE_DISABLED without a cache)
} AxiomaticShape;

// Reads path (OFF/OBJ/PLY) and normalises it (geom_shape_read), builds L and M and the first
// k_eig eigenpairs (geom_shape_operators), then the WKS. Returns 0, or -1 with err naming the
// file and the failed step (s zeroed).
int fmap_axiomatic_shape_load(AxiomaticShape *s, const char *path, const AxiomaticShapeParams *sp,
                              DfmError *err);
// Same from a mesh already in memory (copied, then normalised).
int fmap_axiomatic_shape_from_mesh(AxiomaticShape *s, const Mesh *m, const AxiomaticShapeParams *sp,
                                   DfmError *err);
void fmap_axiomatic_shape_free(AxiomaticShape *s);
// A deep copy of src into dst (dst overwritten). Returns 0 or -1 with err set (dst zeroed).
int fmap_axiomatic_shape_copy(AxiomaticShape *dst, const AxiomaticShape *src, DfmError *err);
// Both shapes of a match: each prepared once. When the target's mesh is the source's (same
// file, or the same vertices and faces under another name), the source's preparation is
// copied instead of repeated (*shared = 1, may be NULL; tgt->times then only has read_ms).
// Returns 0, or -1 with err set (both zeroed).
int fmap_axiomatic_shape_load_pair(AxiomaticShape *src, AxiomaticShape *tgt, const char *path_src,
                                   const char *path_tgt, const AxiomaticShapeParams *sp, int *shared,
                                   DfmError *err);
// The spectral basis view of a shape (of s->ops).
FmapBasis fmap_axiomatic_basis(const AxiomaticShape *s);

// Timings of one match, ms.
typedef struct AxiomaticTimes {
    double fit_ms;      // the FM energy (operators + solve)
    double p2p_ms;      // point map from the fitted C
    double zoomout_ms;  // ZoomOut (0 if not run)
    double fit_cpu_ms, p2p_cpu_ms, zoomout_cpu_ms;  // the same in process CPU time (all threads)
} AxiomaticTimes;

// The point map src → tgt: p2p_st[v] = vertex of tgt matched to vertex v of src.
// Internally x = tgt, y = src: C_{tgt→src} is fitted (C A_tgt ≈ A_src) and its point map sends
// each src vertex to a tgt vertex (pointmap.h).
// Uses the shapes' precomputed operators when they were built at k = fp->k, and tgt's
// clusters for ZoomOut (unless zo sets its own clusters, brute force or another n_clusters).
// Inputs:  zo NULL: no ZoomOut; else its k_init must equal fp->k.
// Outputs: p2p_st (V_src); p2p_st_fm (V_src) the map before ZoomOut, or NULL; times or NULL.
int fmap_axiomatic_match(int *p2p_st, int *p2p_st_fm, const AxiomaticShape *src, const AxiomaticShape *tgt,
                         const AxiomaticParams *fp, const ZoomOutParams *zo, AxiomaticTimes *times,
                         DfmError *err);

#endif
