// Shifted sparse solves for the eigensolver: S - σI with S = M^{-1/2} L M^{-1/2}, factorised
// by CHOLMOD once per shift (symbolic analysis once per matrix).
//
// Why the symmetric scaling: with M diagonal, L φ = λ M φ is the standard problem S ψ = λ ψ
// with ψ = M^{1/2} φ. Then (S - σI)^{-1} = M^{1/2} (L - σM)^{-1} M^{1/2}, a symmetric
// operator in the Euclidean inner product, so ARPACK runs in mode 3 with bmat = 'I' (no
// M-inner products), and the shift enters CHOLMOD as factorize(beta·I + S) with beta = -σ,
// so a new shift needs only a numeric refactorisation on the same pattern.
#ifndef DFM_GEOM_CHOLMOD_UTIL_H
#define DFM_GEOM_CHOLMOD_UTIL_H

#include <cholmod.h>

#include "core/error.h"
#include "geom/sparse.h"

// From this many rows on, the factor is ordered by METIS instead of CHOLMOD's default choice.
#define CHOLMOD_METIS_MIN_ROWS 20000

typedef struct ShiftedSolver {
    cholmod_common c;
    cholmod_sparse S;      // header over L's pattern (stype 1: upper triangle used)
    double *sval;          // (nnz) values of S = M^{-1/2} L M^{-1/2}
    cholmod_factor *F;     // factor of S - σI
    cholmod_dense *X, *Y, *E; // cholmod_solve2 output and workspaces (reused)
    int n;
    int started;
    double sigma;          // shift of the current factor
    int indefinite_ok;     // 1: LDLᵀ without the positive-definite requirement
} ShiftedSolver;

// Inputs:  L (V, V) CSR full symmetric storage (also read as CSC); mass (V) > 0;
//          supernodal: 1 supernodal LLᵀ, 0 simplicial LDLᵀ (needed for interior shifts),
//          -1 let CHOLMOD choose.
// The pattern arrays of L are borrowed (must outlive the solver).
int shifted_solver_init(ShiftedSolver *ss, const SparseD *L, const double *mass, int supernodal,
                        DfmError *err);
// Numeric factorisation of S - σI. Returns 0, 1 if the matrix is not positive definite
// (only checked in LLᵀ mode or when indefinite_ok is 0), or -1 on other errors (err set).
int shifted_solver_factor(ShiftedSolver *ss, double sigma, DfmError *err);
// x = (S - σI)^{-1} b for ncols right-hand sides, b and x (V, ncols) column-major (x may
// alias b). Returns 0 or -1.
int shifted_solver_solve(ShiftedSolver *ss, const double *b, double *x, int ncols, DfmError *err);
// Inertia: number of negative pivots of the current LDLᵀ factor (= number of eigenvalues of S
// below σ, Sylvester's law of inertia). Only meaningful for a simplicial LDLᵀ factor.
int shifted_solver_count_below(const ShiftedSolver *ss);
void shifted_solver_free(ShiftedSolver *ss);

#endif
