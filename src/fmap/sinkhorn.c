// Log-domain Sinkhorn with an unrolled backward (see sinkhorn.h).
#include "fmap/sinkhorn.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

void fmap_exp_nonpositive(double *x, size_t n) {
    const double magic = 0x1.8p52;  // adding it rounds to an integer kept in the low mantissa bits
    const double log2e = 0x1.71547652b82fep0;
    const double ln2_hi = 0x1.62e42fefa3800p-1, ln2_lo = 0x1.ef35793c76730p-45;  // n·ln2_hi is exact
    const double low = -700.0;
    uint64_t magic_bits;
    int64_t low_bits;
    memcpy(&magic_bits, &magic, sizeof magic_bits);
    memcpy(&low_bits, &low, sizeof low_bits);
    for (size_t i = 0; i < n; i++) {
        // Clamp x < −700 to −700 by integer compares of the bit pattern: negative doubles
        // order like their bits read as int64 (GCC vectorises neither double compares nor
        // fmax here under the default trapping-math).
        double v = x[i];
        int64_t vb;
        memcpy(&vb, &v, sizeof vb);
        int64_t below = -(int64_t)((vb > low_bits) & (vb < 0));
        vb = (vb & ~below) | (low_bits & below);
        memcpy(&v, &vb, sizeof v);
        double kk = v * log2e + magic;
        double nd = kk - magic;  // n = round(x / ln2)
        double r = (v - nd * ln2_hi) - nd * ln2_lo;
        double p = 1.0 / 479001600.0;  // Σ_{m ≤ 12} r^m / m!  (Horner), error < 2e-16 on |r| ≤ 0.35
        p = p * r + 1.0 / 39916800.0;
        p = p * r + 1.0 / 3628800.0;
        p = p * r + 1.0 / 362880.0;
        p = p * r + 1.0 / 40320.0;
        p = p * r + 1.0 / 5040.0;
        p = p * r + 1.0 / 720.0;
        p = p * r + 1.0 / 120.0;
        p = p * r + 1.0 / 24.0;
        p = p * r + 1.0 / 6.0;
        p = p * r + 0.5;
        p = p * r + 1.0;
        p = p * r + 1.0;
        uint64_t kb;
        memcpy(&kb, &kk, sizeof kb);
        uint64_t sb = (kb - magic_bits + 1023u) << 52;  // 2^n, n in [−1010, 0]
        double scale;
        memcpy(&scale, &sb, sizeof scale);
        x[i] = p * scale;
    }
}

// Σ_j x_j with four interleaved partial sums (a fixed order: the result is deterministic).
static double sum4(const double *x, int n) {
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    int j = 0;
    for (; j + 4 <= n; j += 4) s0 += x[j], s1 += x[j + 1], s2 += x[j + 2], s3 += x[j + 3];
    for (; j < n; j++) s0 += x[j];
    return (s0 + s1) + (s2 + s3);
}

// out_i = −LSE_j (z_ij + g_j) for every row i. tmp: n2 doubles.
static void row_lse_neg(double *out, const double *z, const double *g, int n1, int n2, double *tmp) {
    for (int i = 0; i < n1; i++) {
        const double *zr = z + (size_t)i * n2;
        double m = -INFINITY;
        for (int j = 0; j < n2; j++) {
            tmp[j] = zr[j] + g[j];
            m = tmp[j] > m ? tmp[j] : m;
        }
        for (int j = 0; j < n2; j++) tmp[j] -= m;
        fmap_exp_nonpositive(tmp, (size_t)n2);
        out[i] = -(m + log(sum4(tmp, n2)));
    }
}

// out_j = c − LSE_i (z_ij + f_i) for every column j, row-major: a max pass, then the sums.
// tmp: 2·n2 doubles.
static void col_lse_neg(double *out, const double *z, const double *f, int n1, int n2, double c, double *tmp) {
    double *mx = tmp, *row = tmp + n2, *sum = out;
    for (int j = 0; j < n2; j++) mx[j] = -INFINITY, sum[j] = 0.0;
    for (int i = 0; i < n1; i++) {
        const double *zr = z + (size_t)i * n2;
        for (int j = 0; j < n2; j++) {
            double v = zr[j] + f[i];
            mx[j] = v > mx[j] ? v : mx[j];
        }
    }
    for (int i = 0; i < n1; i++) {
        const double *zr = z + (size_t)i * n2;
        for (int j = 0; j < n2; j++) row[j] = zr[j] + f[i] - mx[j];
        fmap_exp_nonpositive(row, (size_t)n2);
        for (int j = 0; j < n2; j++) sum[j] += row[j];
    }
    for (int j = 0; j < n2; j++) out[j] = c - (mx[j] + log(sum[j]));
}

void fmap_sinkhorn_log(double *p, double *f_hist, double *g_hist, const double *z, int n1, int n2, int iters,
                       double *scratch) {
    const double c = log((double)n1 / n2);
    double *t1 = scratch, *t2 = scratch;
    memset(g_hist, 0, sizeof(double) * (size_t)n2);  // g⁰ = 0
    for (int t = 1; t <= iters; t++) {
        row_lse_neg(f_hist + (size_t)(t - 1) * n1, z, g_hist + (size_t)(t - 1) * n2, n1, n2, t1);
        col_lse_neg(g_hist + (size_t)t * n2, z, f_hist + (size_t)(t - 1) * n1, n1, n2, c, t2);
    }
    double *f = f_hist + (size_t)iters * n1;
    const double *g = g_hist + (size_t)iters * n2;
    row_lse_neg(f, z, g, n1, n2, t1);
    for (int i = 0; i < n1; i++) {
        double *pr = p + (size_t)i * n2;
        const double *zr = z + (size_t)i * n2;
        for (int j = 0; j < n2; j++) pr[j] = zr[j] + f[i] + g[j];
        fmap_exp_nonpositive(pr, (size_t)n2);
    }
}

void fmap_sinkhorn_log_backward(double *gz, const double *gp, const double *p, const double *z, const double *f_hist,
                                const double *g_hist, int n1, int n2, int iters, double *scratch) {
    const double c = log((double)n1 / n2);
    double *gg = scratch;            // (n2) ∂ℓ/∂g^t
    double *gg_prev = scratch + n2;  // (n2) ∂ℓ/∂g^{t−1}
    double *q = scratch + 2 * n2;    // (n2) one row of Q, then of R
    // The final row softmax.
    for (int j = 0; j < n2; j++) gg[j] = 0.0;
    for (int i = 0; i < n1; i++) {
        const double *pr = p + (size_t)i * n2, *gr = gp + (size_t)i * n2;
        double *zr = gz + (size_t)i * n2;
        double dot = 0.0;
        for (int j = 0; j < n2; j++) dot += gr[j] * pr[j];
        for (int j = 0; j < n2; j++) {
            double s = pr[j] * (gr[j] - dot);
            zr[j] += s;
            gg[j] += s;
        }
    }
    for (int t = iters; t >= 1; t--) {
        const double *f = f_hist + (size_t)(t - 1) * n1;  // f^t
        const double *g = g_hist + (size_t)t * n2;        // g^t
        const double *gprev = g_hist + (size_t)(t - 1) * n2;  // g^{t−1}
        for (int j = 0; j < n2; j++) gg_prev[j] = 0.0;
        for (int i = 0; i < n1; i++) {
            const double *zr = z + (size_t)i * n2;
            double *gzr = gz + (size_t)i * n2;
            // Column step: Q_ij = exp(Z_ij + f_i + g_j − c); Z̄ −= Q ∘ ḡ, f̄_i = −Σ_j Q_ij ḡ_j.
            for (int j = 0; j < n2; j++) q[j] = zr[j] + f[i] + g[j] - c;
            fmap_exp_nonpositive(q, (size_t)n2);
            double acc = 0.0;
            for (int j = 0; j < n2; j++) {
                double v = q[j] * gg[j];
                gzr[j] -= v;
                acc += v;
            }
            double fi = -acc;  // ∂ℓ/∂f^t_i
            // Row step: R_ij = exp(Z_ij + f_i + g^{t−1}_j); Z̄ −= f̄_i R, ḡ^{t−1} −= f̄_i R_i·.
            for (int j = 0; j < n2; j++) q[j] = zr[j] + f[i] + gprev[j];
            fmap_exp_nonpositive(q, (size_t)n2);
            for (int j = 0; j < n2; j++) {
                double v = fi * q[j];
                gzr[j] -= v;
                gg_prev[j] -= v;
            }
        }
        memcpy(gg, gg_prev, sizeof(double) * (size_t)n2);
    }
}
