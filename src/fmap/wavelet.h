// Spectral manifold wavelet filters (Hammond, Vandergheynst, Gribonval, "Wavelets on graphs
// via spectral graph theory", ACHA 2011) with the Meyer-type tight frame of Leonardi and Van
// De Ville ("Tight wavelet frames on multislice graphs", IEEE TSP 2013), as used by the WTFM
// layer (wtfm_layer.h) and MWP (mwp.h).
//
// A filter bank of nf kernels on the eigenvalues of one shape: a low-pass scaling kernel h
// and nf − 1 band-pass Meyer wavelets ψ at dyadic scales, all relative to a maximum
// eigenvalue λ_max ("adaptive bandwidth": the bands follow the shape's own spectrum):
//     g_0(λ) = h(t_1 λ),   g_s(λ) = ψ(t_s λ) for s = 1 .. nf − 1,
//     t_s = (4 / (3 λ_max)) · 2^(nf − 1 − s)   (and t_1 for the scaling kernel; with nf = 1
//     the scaling kernel alone at t = 2 / (3 λ_max)).
// With ν(x) = x⁴ (35 − 84x + 70x² − 20x³) on [0, 1] (clamped outside),
//     h(x) = 1 (x < 2/3), cos(π/2 · ν(3x/2 − 1)) (2/3 ≤ x < 4/3), 0 beyond;
//     ψ(x) = sin(π/2 · ν(3x/2 − 1)) (2/3 ≤ x < 4/3), cos(π/2 · ν(3x/4 − 1)) (4/3 ≤ x < 8/3),
//            0 elsewhere.
// Neighbouring kernels overlap as cos/sin of the same argument, so the bank is a Parseval
// tight frame on [0, λ_max]: Σ_s g_s(λ)² = 1 exactly (to rounding) for 0 ≤ λ ≤ λ_max. With
// nf = 1 the single kernel is 1 on [0, λ_max] (the WTFM layer degenerates to the plain one).
// Each band covers a factor of 4 in λ: kernels s and s' > s + 1 never overlap.
#ifndef DFM_FMAP_WAVELET_H
#define DFM_FMAP_WAVELET_H

#include "core/error.h"

#define FMAP_WAVELET_MAX_SCALES 32

// Inputs:  evals (k) eigenvalues (negative round-off such as −1e-13 is clamped to 0);
//          lambda_max > 0 (WTFM: the shape's largest eigenvalue used, evals[k − 1]);
//          1 ≤ nf ≤ FMAP_WAVELET_MAX_SCALES.
// Outputs: g (nf, k) row-major: g[s][j] = g_s(evals[j]).
// Returns 0, or -1 with err set (bad nf, λ_max not positive and finite, NaN eigenvalue).
int fmap_wavelet_filters(double *g, const double *evals, int k, double lambda_max, int nf, DfmError *err);

// The cross kernel of two filter banks with the same nf: K[i][j] = Σ_s gy[s][i] gx[s][j].
// Inputs:  gx (nf, kx), gy (nf, ky). Outputs: kern (ky, kx) row-major.
// K_yx is what the multiscale constraints reduce to (wtfm_layer.h): Σ_s G_y,s M G_x,s = M ∘ K_yx
// for diagonal G_s = diag(g_s) and any (ky, kx) matrix M.
void fmap_wavelet_kernel(double *kern, const double *gx, int kx, const double *gy, int ky, int nf);

#endif
