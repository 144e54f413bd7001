// All per-shape operators that learning needs, built once per mesh (and cached on disk,
// see op_cache.h): mass, L, eigenbasis, tangent frames, gradX/gradY.
#ifndef DFM_GEOM_OPERATORS_H
#define DFM_GEOM_OPERATORS_H

#include "core/error.h"
#include "geom/mesh.h"
#include "geom/sparse.h"

typedef struct Operators {
    int nv;           // V
    int k;            // K eigenpairs kept
    double area;      // total area (1 after normalisation)
    double *mass;     // (V) lumped mass
    SparseD L;        // (V, V) cotan stiffness
    double *evals;    // (K) ascending
    double *evecs;    // (V, K) row-major, M-orthonormal
    double *frames;   // (V, 3, 3): per vertex basisX, basisY, normal (rows)
    SparseD gradX;    // (V, V) real part of the per-vertex complex gradient
    SparseD gradY;    // (V, V) imaginary part
} Operators;

// Inputs:  m a validated (normally normalised) mesh; k eigenpairs.
// Outputs: ops, every field allocated. Returns 0 or -1 with err set.
// (geom/shape_prepare.h is the way from a mesh file to these, through the operator cache.)
int geom_operators_build(const Mesh *m, int k, Operators *ops, DfmError *err);
void geom_operators_free(Operators *ops);

// Which fields a build fills.
typedef enum OperatorsParts {
    OPERATORS_ALL = 0,       // every field (what DiffusionNet needs)
    OPERATORS_SPECTRUM = 1,  // nv, k, area, mass, evals, evecs; L, frames, gradX, gradY empty
                             // (what a functional map needs: the axiomatic path)
} OperatorsParts;

// Wall-clock and process-CPU milliseconds of each stage of a build (benchmarks, progress
// lines); stages not run are 0.
typedef struct OperatorsTimings {
    double ms_laplacian;  // L and M
    double ms_eigs;       // K eigenpairs
    double ms_frames;     // vertex normals + tangent frames
    double ms_grad;       // gradX / gradY
    double ms_total;
    double cpu_ms_laplacian, cpu_ms_eigs, cpu_ms_frames, cpu_ms_grad, cpu_ms_total;  // the same, CPU
} OperatorsTimings;

// As geom_operators_build, also reporting the time of each stage (timings may be NULL).
int geom_operators_build_timed(const Mesh *m, int k, Operators *ops, OperatorsTimings *timings, DfmError *err);
// As geom_operators_build_timed, filling only `parts` (the spectrum's numbers are the same
// bytes either way: L and M, then the eigensolve, in the same order).
int geom_operators_build_parts(const Mesh *m, int k, OperatorsParts parts, Operators *ops,
                               OperatorsTimings *timings, DfmError *err);
// Frees L, frames, gradX and gradY, keeping the spectrum (OPERATORS_SPECTRUM's fields).
void geom_operators_keep_spectrum(Operators *ops);
// A deep copy of src (the fields it has) into dst (overwritten). Returns 0, or -1 with err set
// (dst zeroed).
int geom_operators_copy(Operators *dst, const Operators *src, DfmError *err);

#endif
