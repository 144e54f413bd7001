#include "nn/input_features.h"

#include <math.h>
#include <stdlib.h>

#include "geom/descriptors.h"

void random_rotation_so3(double R[9], Rng *rng) {
    double q[4], n = 0;
    do {
        n = 0;
        for (int i = 0; i < 4; i++) {
            q[i] = rng_normal(rng);
            n += q[i] * q[i];
        }
    } while (n < 1e-12);
    n = sqrt(n);
    double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    R[0] = 1 - 2 * (y * y + z * z);
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = 1 - 2 * (x * x + z * z);
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = 1 - 2 * (x * x + y * y);
}

void random_rotation_y(double R[9], Rng *rng) {
    double a = 2 * M_PI * rng_uniform(rng), c = cos(a), s = sin(a);
    double M[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
    for (int i = 0; i < 9; i++) R[i] = M[i];
}

void input_features_xyz(real *out, const double *verts, int nv, XyzRotation rot, Rng *rng,
                        double R_out[9]) {
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (rot == XYZ_ROTATE_NONE) {  // the coordinates themselves (1·x + 0·y + 0·z turns −0 into +0)
        for (size_t q = 0; q < (size_t)nv * 3; q++) out[q] = (real)verts[q];
        if (R_out)
            for (int i = 0; i < 9; i++) R_out[i] = R[i];
        return;
    }
    if (rot == XYZ_ROTATE_SO3) random_rotation_so3(R, rng);
    if (rot == XYZ_ROTATE_Y) random_rotation_y(R, rng);
    for (int i = 0; i < nv; i++)
        for (int r = 0; r < 3; r++) {
            const double *v = verts + 3 * (size_t)i;
            out[3 * (size_t)i + r] = (real)(R[3 * r] * v[0] + R[3 * r + 1] * v[1] + R[3 * r + 2] * v[2]);
        }
    if (R_out)
        for (int i = 0; i < 9; i++) R_out[i] = R[i];
}

static int to_real(real *out, const double *in, size_t n) {
    for (size_t i = 0; i < n; i++) out[i] = (real)in[i];
    return 0;
}

int input_features_hks(real *out, const double *evals, const double *evecs, int nv, int k, int nt,
                       DfmError *err) {
    if (nv <= 0 || k <= 0 || nt <= 0)
        return dfm_error_set(err, "HKS features: need V, K and the number of times positive (V=%d K=%d T=%d)",
                             nv, k, nt);
    double *times = malloc(sizeof(double) * (size_t)nt);
    double *tmp = malloc(sizeof(double) * (size_t)nv * nt);
    int rc = -1;
    if (!times || !tmp) {
        dfm_error_set(err, "HKS features: out of memory (V=%d, T=%d)", nv, nt);
    } else {
        geom_hks_default_times(times, nt);
        rc = geom_hks(tmp, evals, evecs, nv, k, times, nt, err);
        if (rc == 0) to_real(out, tmp, (size_t)nv * nt);
    }
    free(times);
    free(tmp);
    return rc;
}

int input_features_wks(real *out, const double *evals, const double *evecs, int nv, int k, int ne,
                       DfmError *err) {
    if (nv <= 0 || k <= 0 || ne <= 0)
        return dfm_error_set(err, "WKS features: need V, K and the number of energies positive (V=%d K=%d E=%d)",
                             nv, k, ne);
    double *tmp = malloc(sizeof(double) * (size_t)nv * ne);
    if (!tmp) return dfm_error_set(err, "WKS features: out of memory (V=%d, E=%d)", nv, ne);
    int rc = geom_wks(tmp, evals, evecs, nv, k, ne, err);
    if (rc == 0) to_real(out, tmp, (size_t)nv * ne);
    free(tmp);
    return rc;
}
