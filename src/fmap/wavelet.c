// Meyer-type spectral wavelet filters (see wavelet.h).
#include "fmap/wavelet.h"

#include <math.h>
#include <string.h>

// The Meyer auxiliary polynomial ν on [0, 1]: ν(0) = 0, ν(1) = 1, ν(x) + ν(1 − x) = 1,
// three vanishing derivatives at both ends.
static double meyer_nu(double x) {
    if (x <= 0.0) return 0.0;
    if (x >= 1.0) return 1.0;
    return x * x * x * x * (35.0 - 84.0 * x + 70.0 * x * x - 20.0 * x * x * x);
}

static double meyer_scaling(double x) {
    if (x < 2.0 / 3.0) return 1.0;
    if (x < 4.0 / 3.0) return cos(0.5 * M_PI * meyer_nu(1.5 * x - 1.0));
    return 0.0;
}

static double meyer_wavelet(double x) {
    if (x < 2.0 / 3.0) return 0.0;
    if (x < 4.0 / 3.0) return sin(0.5 * M_PI * meyer_nu(1.5 * x - 1.0));
    if (x < 8.0 / 3.0) return cos(0.5 * M_PI * meyer_nu(0.75 * x - 1.0));
    return 0.0;
}

int fmap_wavelet_filters(double *g, const double *evals, int k, double lambda_max, int nf, DfmError *err) {
    if (nf < 1 || nf > FMAP_WAVELET_MAX_SCALES)
        return dfm_error_set(err, "fmap_wavelet_filters: %d scales; use 1 to %d", nf, FMAP_WAVELET_MAX_SCALES);
    if (!(lambda_max > 0.0) || !isfinite(lambda_max))
        return dfm_error_set(err,
                             "fmap_wavelet_filters: lambda_max = %g must be positive and finite (the largest "
                             "eigenvalue used; a zero spectrum has no frequency bands)",
                             lambda_max);
    for (int j = 0; j < k; j++)
        if (!isfinite(evals[j])) return dfm_error_set(err, "fmap_wavelet_filters: eigenvalue %d is %g", j, evals[j]);
    const double t0 = 4.0 / (3.0 * lambda_max);  // the finest scale: its wavelet peaks at λ_max
    for (int s = 0; s < nf; s++) {
        // Scale of kernel s: the scaling kernel shares the scale of wavelet 1 (nf = 1: half of t0).
        int e = s == 0 ? nf - 2 : nf - 1 - s;
        double t = ldexp(t0, e);
        for (int j = 0; j < k; j++) {
            double x = t * (evals[j] > 0.0 ? evals[j] : 0.0);
            g[(size_t)s * k + j] = s == 0 ? meyer_scaling(x) : meyer_wavelet(x);
        }
    }
    return 0;
}

void fmap_wavelet_kernel(double *kern, const double *gx, int kx, const double *gy, int ky, int nf) {
    memset(kern, 0, sizeof(double) * (size_t)kx * ky);
    for (int s = 0; s < nf; s++)
        for (int i = 0; i < ky; i++) {
            double a = gy[(size_t)s * ky + i];
            if (a == 0.0) continue;
            double *row = kern + (size_t)i * kx;
            const double *b = gx + (size_t)s * kx;
            for (int j = 0; j < kx; j++) row[j] += a * b[j];
        }
}
