// The row distance every exact nearest-neighbour search of fmap ranks by (pointmap.c's brute
// force and warm search, nn_tree.c's ball tree). One definition, so that all of them compute
// bit-identical distances and therefore return the same neighbours, ties included.
//
// row_dist2_bounded(a, b, dim, limit): the exact double squared distance ‖a − b‖², or a value
// > limit as soon as a partial sum exceeds limit: the partial sums only grow (adding squares;
// rounding is monotone), so a result > limit means the full distance is > limit too, and a
// result ≤ limit is the full distance itself (same sums, same order). Eight partial sums in
// two 4-wide vectors (GCC/Clang vector extension), combined as ((s0+s4)+(s1+s5))+((s2+s6)+(s3+s7));
// the bound is checked every 16 coordinates. Plain C arithmetic, no BLAS: the result does not
// depend on the OpenBLAS kernel or the thread count.
#ifndef DFM_FMAP_NN_DIST_H
#define DFM_FMAP_NN_DIST_H

#include <math.h>
#include <string.h>

typedef double nn_v4d __attribute__((vector_size(32)));
typedef float nn_v4f __attribute__((vector_size(16)));
typedef long long nn_v4l __attribute__((vector_size(32)));

static inline nn_v4d nn_load4(const double *p) {
    nn_v4d v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline double nn_combine(nn_v4d lo, nn_v4d hi) {
    nn_v4d t = lo + hi;
    return (t[0] + t[1]) + (t[2] + t[3]);
}

static inline double row_dist2_bounded(const double *a, const double *b, int dim, double limit) {
    nn_v4d lo = {0, 0, 0, 0}, hi = {0, 0, 0, 0};
    int t = 0;
    for (; t + 8 <= dim; t += 8) {
        nn_v4d d0 = nn_load4(a + t) - nn_load4(b + t), d1 = nn_load4(a + t + 4) - nn_load4(b + t + 4);
        lo += d0 * d0;
        hi += d1 * d1;
        if ((t & 15) == 8 && nn_combine(lo, hi) > limit) return nn_combine(lo, hi);
    }
    for (int u = 0; t < dim; t++, u++) {
        double d = a[t] - b[t];
        if (u < 4) lo[u] += d * d;
        else hi[u - 4] += d * d;
    }
    return nn_combine(lo, hi);
}

static inline double row_dist2(const double *a, const double *b, int dim) {
    return row_dist2_bounded(a, b, dim, INFINITY);
}

// ‖a‖², vectorised like row_dist2 (a serial sum would wait on each addition).
static inline double row_norm2(const double *a, int dim) {
    nn_v4d lo = {0, 0, 0, 0}, hi = {0, 0, 0, 0};
    int t = 0;
    for (; t + 8 <= dim; t += 8) {
        nn_v4d x0 = nn_load4(a + t), x1 = nn_load4(a + t + 4);
        lo += x0 * x0;
        hi += x1 * x1;
    }
    double s = nn_combine(lo, hi);
    for (; t < dim; t++) s += a[t] * a[t];
    return s;
}

#endif
