// The cotangent Laplacian, the lumped mass and the Laplace-Beltrami eigenbasis of a mesh.
//
// L is the cotangent stiffness matrix, symmetric positive semi-definite:
// L_ij = -(cot a_ij + cot b_ij) / 2 for an edge ij, L_ii = -sum_j L_ij. The mass is diagonal,
// M_ii = a third of the area of the triangles around vertex i. The eigenbasis solves
// L phi = lambda M phi for the K smallest eigenvalues (ARPACK-NG shift-invert on CHOLMOD
// factors; dense LAPACK for V <= 800), M-orthonormal (Phi^T M Phi = I), each eigenvector's
// sign fixed (its entry of largest magnitude is positive). docs/conventions.md and
// docs/math.md have the details.
// Everything is computed on the mesh as it is: call dfm_mesh_normalize first for dfm's units
// (unit area), as dfm match does.
#ifndef DFM_OPERATORS_H
#define DFM_OPERATORS_H

#include "dfm/common.h"
#include "dfm/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

// The number of stored entries of L (the diagonal and both triangles).
// Returns it, or -1 with err set (e.g. a vertex in no face).
DFM_API int dfm_laplacian_nnz(const DfmMesh *mesh, DfmError *err);

// L in compressed sparse rows, columns sorted within a row, exactly symmetric; and the mass.
// Outputs: row_ptr (V + 1), cols (nnz), vals (nnz) with nnz = dfm_laplacian_nnz(mesh);
//          mass (V). Returns 0, or -1 with err set.
DFM_API int dfm_laplacian(int *row_ptr, int *cols, double *vals, double *mass, const DfmMesh *mesh,
                          DfmError *err);

// The k smallest eigenpairs of L phi = lambda M phi.
// Inputs:  k with 1 <= k < V (k up to at least 300 is routine).
// Outputs: evals (k) ascending (the first is ~0 on a connected mesh); evecs (V, k) with the
//          eigenvectors as columns; mass (V), or NULL.
// Returns 0, or -1 with err set.
DFM_API int dfm_eigenbasis(double *evals, double *evecs, double *mass, const DfmMesh *mesh, int k, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
