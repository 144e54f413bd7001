// Evaluation of point maps against ground truth: mean geodesic error and PCK curves.
//
// Protocol of the field (docs/math.md §9 "The evaluation protocol"):
// for a pair (x → y) with a predicted point map p2p_xy (V_x, vertex of x → vertex of y) and
// ground-truth correspondences gt_x[i] <-> gt_y[i] (i = 0..n-1, 0-based vertex ids), the
// error of point i is  d_Y(p2p_xy[gt_x[i]], gt_y[i]) / sqrt(area(Y)),  d_Y the geodesic
// distance on the target. A pair's score is the mean over the n points, reported ×100; a set
// of pairs is summarised by the mean (and the median) of the pair scores. PCK(t) is the
// fraction of points (pooled over pairs, each pair has the same weight when n is the same)
// whose error is ≤ t, for thresholds t in [0, 0.25].
//
// Geodesics come from a per-target table (FmapGeoTable): the distances on y from every
// vertex that appears in gt_y to every vertex of y, computed once per target shape and
// shared by all pairs with that target. fmap_geo_table_build computes it with the heat
// method (Crane, Weischedel, Wardetzky 2013; geom/heat_geodesics.h).
#ifndef DFM_FMAP_EVAL_H
#define DFM_FMAP_EVAL_H

#include <stdbool.h>
#include <stdio.h>

#include "core/error.h"
#include "geom/mesh.h"

// Geodesic distances on one target shape from a set of source vertices.
typedef struct FmapGeoTable {
    int nv;            // V of the target
    int nsrc;          // number of source vertices (rows)
    int *row_of;       // (V): row of dist for a source vertex, -1 for the others
    float *dist;       // (nsrc, V) geodesic distances divided by sqrt(area)
    double sqrt_area;  // sqrt of the total area of the mesh the distances were computed on
} FmapGeoTable;

// Builds the table with heat-method geodesics on mesh m from the distinct vertices of
// sources (n entries, 0-based, duplicates allowed).
// Returns 0, or -1 with err set (index out of range, geodesic solver failure, memory).
int fmap_geo_table_build(FmapGeoTable *tab, const Mesh *m, const int *sources, int n, DfmError *err);
// Builds a table from distances computed elsewhere: dist_rows (nsrc, V) for the distinct
// vertices src_ids (nsrc), already divided by sqrt_area (copied). For tests and other
// geodesic solvers.
int fmap_geo_table_from_rows(FmapGeoTable *tab, int nv, const int *src_ids, int nsrc,
                             const float *dist_rows, double sqrt_area, DfmError *err);
void fmap_geo_table_free(FmapGeoTable *tab);

// Per-point errors of one pair.
// Inputs:  p2p_xy (nv_x) vertex of x → vertex of y; gt_x, gt_y (n) 0-based; tab for y, built
//          from (at least) the vertices of gt_y.
// Outputs: errors (n) normalised geodesic errors (not ×100), or NULL; *mean_x100 the pair's
//          mean ×100, or NULL.
// Returns 0, or -1 with err set (index out of range, gt vertex not in the table).
int fmap_eval_pair(double *errors, double *mean_x100, const int *p2p_xy, int nv_x, const int *gt_x,
                   const int *gt_y, int n, const FmapGeoTable *tab, DfmError *err);

// The ground-truth vertex map x → y from the correspondences (gt_x[i] → gt_y[i]; where a
// vertex of x appears several times, the last i wins, as NumPy's p2p[gt_x] = gt_y; vertices
// of x not in gt_x map to gt_y[0]). Output p2p_xy (nv_x). Returns 0 or -1 (index range).
int fmap_gt_pointmap(int *p2p_xy, int nv_x, const int *gt_x, const int *gt_y, int n, int nv_y,
                     DfmError *err);

// The best vertex map x → y the protocol can score: each vertex of x that some ground-truth
// points share is sent to the vertex of y with the least summed error over those points (their
// geodesic 1-median on y under tab's distances), so no map from vertices to vertices scores
// lower on this pair. It differs from fmap_gt_pointmap only where several points share a
// source vertex with different partners, which coarse or decimated sources do (the floor of
// a remeshed set). Vertices of x not in gt_x map to gt_y[0].
// Inputs:  gt_x, gt_y (n) 0-based; tab for y, built from (at least) the vertices of gt_y.
// Outputs: p2p_xy (nv_x).
// Cost: V_y per ground-truth point whose source vertex is shared with another partner.
// Returns 0, or -1 with err set (index out of range, gt vertex not in the table, memory).
int fmap_best_vertex_map(int *p2p_xy, int nv_x, const int *gt_x, const int *gt_y, int n, const FmapGeoTable *tab,
                         DfmError *err);

// PCK curve: pck[t] = fraction of errors (n) ≤ thresholds[t] (nt). Non-decreasing when the
// thresholds are. Errors are normalised distances (not ×100).
void fmap_pck(double *pck, const double *errors, long n, const double *thresholds, int nt);
// nt thresholds evenly spaced in [0, t_max] (t_max = 0.25 by convention), nt ≥ 2.
void fmap_pck_thresholds(double *thresholds, int nt, double t_max);

// One evaluated pair, for the CSV and the table.
typedef struct FmapPairResult {
    char src[64];      // source shape name (e.g. "tr_reg_080")
    char tgt[64];      // target shape name
    double err_x100;   // mean geodesic error ×100
    double seconds;    // time spent computing the map (0 if not measured)
    bool has_sym;      // sym_x100 is set (the target has a symmetric ground truth)
    double sym_x100;   // mean error ×100 against the symmetric ground truth: gt_x[i] should map to
                       // the mirror image sym_y[i] of template point i. Lower than err_x100 means
                       // the map is left-right flipped rather than merely inaccurate.
} FmapPairResult;

// Summary over pairs.
typedef struct FmapEvalSummary {
    int n_pairs;
    double mean_x100;    // mean of the pair scores
    double median_x100;  // median pair score (mean of the two middle ones for even counts)
    double min_x100, max_x100;
    double mean_seconds;
    int n_sym;            // pairs with has_sym
    int n_flipped;        // of those, pairs with sym_x100 < err_x100 (left-right flipped)
    double sym_aware_mean_x100;  // mean of min(err, sym) over the n_sym pairs (NAN if none):
                                 // the score if symmetric matches counted as correct
} FmapEvalSummary;

void fmap_eval_summarize(FmapEvalSummary *s, const FmapPairResult *pairs, int n_pairs);

// CSV "source,target,error_x100,seconds" with one row per pair (plus a column error_sym_x100,
// empty where unknown, when any pair has_sym), then nothing else; written to
// a unique path.tmp.XXXXXX and renamed (core/atomic_file.h). Returns 0 or -1 with err naming
// the path.
int fmap_eval_write_pairs_csv(const char *path, const FmapPairResult *pairs, int n_pairs, DfmError *err);
// CSV "threshold,pck", one row per threshold; atomic as above.
int fmap_eval_write_pck_csv(const char *path, const double *thresholds, const double *pck, int nt,
                            DfmError *err);
// Prints a table of the summary (and, if pck is non-NULL, the PCK at a few thresholds) to f.
void fmap_eval_print_table(FILE *f, const char *title, const FmapEvalSummary *s,
                           const double *thresholds, const double *pck, int nt);

#endif
