// Spectral point descriptors from an eigenbasis (dfm_eigenbasis: L phi = lambda M phi,
// Phi^T M Phi = I).
//
// HKS, the heat kernel signature (Sun, Ovsjanikov, Guibas, SGP 2009):
//     HKS(x, t) = sum_k exp(-lambda_k t) phi_k(x)^2, over all K given eigenpairs.
// WKS, the wave kernel signature (Aubry, Schlickewei, Cremers 2011), with log-normal energy
// filters as in pyFM's auto_WKS: over the eigenpairs with lambda_k > 1e-5 lambda_max,
// energies linspace(e_min + 2 s, e_max - 2 s, E) of log lambda, s = 7 (e_max - e_min) / E,
// each normalised (sum_k c_jk phi_k(x)^2 / sum_k c_jk).
// docs/math.md has both; src/geom/descriptors.h their tested properties.
#ifndef DFM_DESCRIPTORS_H
#define DFM_DESCRIPTORS_H

#include "dfm/common.h"

#ifdef __cplusplus
extern "C" {
#endif

// Inputs:  evals (k) ascending; evecs (nv, k); times (nt) >= 0, or NULL for dfm's default
//          times logspace(-2, 0, nt) (the DiffusionNet reference's, for unit-area meshes).
// Outputs: hks (nv, nt). Returns 0, or -1 with err set (sizes, a negative time).
DFM_API int dfm_hks(double *hks, const double *evals, const double *evecs, int nv, int k, const double *times,
                    int nt, DfmError *err);

// Inputs:  evals (k) ascending with at least two above 1e-5 lambda_max; evecs (nv, k); ne >= 1
//          energies (100 is usual).
// Outputs: wks (nv, ne). Returns 0, or -1 with err set.
DFM_API int dfm_wks(double *wks, const double *evals, const double *evecs, int nv, int k, int ne, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
