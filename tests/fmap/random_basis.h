// Test helper shared by the functional-map tests: a random lumped mass and an M-orthonormal
// basis, as a mesh's eigenvectors would be (include after cmocka.h and lapacke.h).
#ifndef DFM_TESTS_FMAP_RANDOM_BASIS_H
#define DFM_TESTS_FMAP_RANDOM_BASIS_H

#include <math.h>
#include <stdlib.h>

#include "core/rng.h"

// Outputs: mass (V) in [0.5, 1.5)/V, phi (V, k) row-major with Φᵀ M Φ = I: QR of M^{1/2} G for
// a Gaussian G, then M^{-1/2}.
static void random_basis(double *phi, double *mass, int nv, int k, Rng *rng) {
    for (int v = 0; v < nv; v++) mass[v] = (0.5 + rng_uniform(rng)) / nv;
    double *q = malloc(sizeof(double) * (size_t)nv * k);  // (V, k) column-major
    double *tau = malloc(sizeof(double) * k);
    for (int j = 0; j < k; j++)
        for (int v = 0; v < nv; v++) q[(size_t)j * nv + v] = sqrt(mass[v]) * rng_normal(rng);
    assert_int_equal(LAPACKE_dgeqrf(LAPACK_COL_MAJOR, nv, k, q, nv, tau), 0);
    assert_int_equal(LAPACKE_dorgqr(LAPACK_COL_MAJOR, nv, k, k, q, nv, tau), 0);
    for (int v = 0; v < nv; v++)
        for (int j = 0; j < k; j++) phi[(size_t)v * k + j] = q[(size_t)j * nv + v] / sqrt(mass[v]);
    free(q);
    free(tau);
}

#endif
