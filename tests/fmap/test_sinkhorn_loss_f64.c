// The log-domain Sinkhorn kernel (sinkhorn.h) and the Sinkhorn alignment loss
// (sinkhorn_loss.h): the vectorised exp against libm; the iterations against a naive
// independent implementation (libm exp, column-wise log-sum-exp) and the marginals; the
// unrolled backward against central differences for T = 0, 1, 3, 10, 30; the loss op's
// gradient check (several ε, T, sample sizes, rectangular C); zero loss for the exact map of
// a vertex-permuted mesh and growth with noise; clear errors.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "autograd/gradcheck.h"
#include "autograd/graph.h"
#include "autograd/ops.h"
#include "autograd/params.h"
#include "blob_mesh.h"
#include "core/rng.h"
#include "fmap/pointmap.h"
#include "fmap/sinkhorn.h"
#include "fmap/ops/sinkhorn_loss.h"
#include "random_basis.h"

static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

static void test_exp(void **state) {
    (void)state;
    enum { N = 200001 };
    double *x = malloc(sizeof(double) * N), *y = malloc(sizeof(double) * N);
    for (int i = 0; i < N; i++) x[i] = y[i] = -700.0 * i / (N - 1) - 1e-4 * (i % 13) * (i < N - 13);
    x[0] = y[0] = 0.0;
    x[1] = y[1] = -0.0;
    x[2] = y[2] = 1e-13;  // round-off above 0
    x[3] = y[3] = -1e-300;
    fmap_exp_nonpositive(x, N);
    double worst = 0;
    for (int i = 0; i < N; i++) {
        double e = exp(y[i]);
        worst = fmax(worst, fabs(x[i] - e) / e);
    }
    printf("exp: max relative error against libm on [-700, 1e-13]: %.3g\n", worst);
    assert_true(worst < 5e-16);
    assert_true(x[0] == 1.0 && x[1] == 1.0);
    double below[3] = {-700.5, -1e5, -INFINITY};
    fmap_exp_nonpositive(below, 3);
    for (int i = 0; i < 3; i++) assert_true(below[i] >= 0 && below[i] < 1e-300);
    free(x), free(y);
}

// Naive reference: the same iterations with libm exp, written column by column.
static void naive_sinkhorn(double *p, const double *z, int n1, int n2, int iters) {
    double *f = calloc((size_t)n1, sizeof(double)), *g = calloc((size_t)n2, sizeof(double));
    double c = log((double)n1 / n2);
    for (int t = 0; t <= iters; t++) {
        for (int i = 0; i < n1; i++) {
            double m = -INFINITY, s = 0;
            for (int j = 0; j < n2; j++) m = fmax(m, z[i * n2 + j] + g[j]);
            for (int j = 0; j < n2; j++) s += exp(z[i * n2 + j] + g[j] - m);
            f[i] = -(m + log(s));
        }
        if (t == iters) break;
        for (int j = 0; j < n2; j++) {
            double m = -INFINITY, s = 0;
            for (int i = 0; i < n1; i++) m = fmax(m, z[i * n2 + j] + f[i]);
            for (int i = 0; i < n1; i++) s += exp(z[i * n2 + j] + f[i] - m);
            g[j] = c - (m + log(s));
        }
    }
    for (int i = 0; i < n1; i++)
        for (int j = 0; j < n2; j++) p[i * n2 + j] = exp(z[i * n2 + j] + f[i] + g[j]);
    free(f), free(g);
}

static void run_sinkhorn(double *p, const double *z, int n1, int n2, int iters, double **f, double **g) {
    *f = malloc(sizeof(double) * (size_t)(iters + 1) * n1);
    *g = malloc(sizeof(double) * (size_t)(iters + 1) * n2);
    double *scratch = malloc(sizeof(double) * 2 * n2);
    fmap_sinkhorn_log(p, *f, *g, z, n1, n2, iters, scratch);
    free(scratch);
}

static void test_sinkhorn_forward(void **state) {
    (void)state;
    int n1 = 30, n2 = 40;
    Rng rng;
    rng_seed(&rng, 1);
    double *z = malloc(sizeof(double) * n1 * n2), *p = malloc(sizeof(double) * n1 * n2),
           *q = malloc(sizeof(double) * n1 * n2);
    // A mild kernel (the marginals converge) and a sharp one (−D/ε with ε small: entries down
    // to −2000, where a kernel-domain Sinkhorn underflows; the iterations still agree).
    int ts[] = {0, 1, 5, 50, 500};
    double prev_col = INFINITY;
    for (int t = 0; t < 10; t++) {
        if (t % 5 == 0)
            for (int i = 0; i < n1 * n2; i++) z[i] = (t ? -2000.0 : -5.0) * rng_uniform(&rng);
        if (t == 5) {
            assert_true(prev_col < 1e-9);  // the mild kernel converged to both marginals
            prev_col = INFINITY;
        }
        double *f, *g;
        run_sinkhorn(p, z, n1, n2, ts[t % 5], &f, &g);
        naive_sinkhorn(q, z, n1, n2, ts[t % 5]);
        double d = 0, row = 0, col = 0;
        for (int i = 0; i < n1 * n2; i++) d = fmax(d, fabs(p[i] - q[i]));
        for (int i = 0; i < n1; i++) {
            double s = 0;
            for (int j = 0; j < n2; j++) s += p[i * n2 + j];
            row = fmax(row, fabs(s - 1));
        }
        for (int j = 0; j < n2; j++) {
            double s = 0;
            for (int i = 0; i < n1; i++) s += p[i * n2 + j];
            col = fmax(col, fabs(s - (double)n1 / n2));
        }
        printf("%s kernel, T=%d: max |P - naive| %.3g, row sums err %.3g, column sums err %.3g\n", t < 5 ? "mild" : "sharp",
               ts[t % 5], d, row, col);
        assert_true(d < 1e-12);
        assert_true(row < 1e-12);
        assert_true(col <= prev_col + 1e-12);
        prev_col = col;
        free(f), free(g);
    }
    free(z), free(p), free(q);
}

// ℓ = Σ W ∘ P as a function of Z: the unrolled backward against central differences.
static void test_sinkhorn_backward(void **state) {
    (void)state;
    int n1 = 6, n2 = 9;
    Rng rng;
    rng_seed(&rng, 2);
    double z[54], w[54], p[54], gz[54], scratch[27];
    for (int i = 0; i < n1 * n2; i++) z[i] = -3.0 * rng_uniform(&rng), w[i] = rng_normal(&rng);
    int ts[] = {0, 1, 3, 10, 30};
    for (int t = 0; t < 5; t++) {
        int T = ts[t];
        double *f, *g;
        run_sinkhorn(p, z, n1, n2, T, &f, &g);
        memset(gz, 0, sizeof gz);
        fmap_sinkhorn_log_backward(gz, w, p, z, f, g, n1, n2, T, scratch);
        double worst = 0, norm = 0, h = 1e-6;
        for (int q = 0; q < n1 * n2; q++) {
            double save = z[q], lp = 0, lm = 0;
            double *fp, *gp;
            z[q] = save + h;
            run_sinkhorn(p, z, n1, n2, T, &fp, &gp);
            for (int e = 0; e < n1 * n2; e++) lp += w[e] * p[e];
            free(fp), free(gp);
            z[q] = save - h;
            run_sinkhorn(p, z, n1, n2, T, &fp, &gp);
            for (int e = 0; e < n1 * n2; e++) lm += w[e] * p[e];
            free(fp), free(gp);
            z[q] = save;
            double num = (lp - lm) / (2 * h);
            worst = fmax(worst, fabs(num - gz[q]));
            norm = fmax(norm, fabs(num));
        }
        printf("Sinkhorn backward T=%d: max |analytic - numeric| %.3g (max |grad| %.3g)\n", T, worst, norm);
        assert_true(worst < 1e-8);
        assert_true(norm > 1e-3);
        free(f), free(g);
    }
}

// ---- the loss op ----------------------------------------------------------------------------

typedef struct LossCase {
    SinkhornShape x, y;
    double eps;
    int iters;
} LossCase;

static Tensor *loss_fn(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    LossCase *lc = ctx;
    return fmap_loss_sinkhorn(g, in[0], &lc->x, &lc->y, lc->eps, lc->iters);
}

static void run_loss_gradcheck(int nv, int kx, int ky, int n1, int n2, double eps, int iters, unsigned long long seed) {
    Rng rng;
    rng_seed(&rng, seed);
    int big = kx > ky ? kx : ky;
    double *phx = malloc(sizeof(double) * nv * big), *mx = malloc(sizeof(double) * nv);
    double *phy = malloc(sizeof(double) * nv * big), *my = malloc(sizeof(double) * nv);
    random_basis(phx, mx, nv, big, &rng);
    random_basis(phy, my, nv, big, &rng);
    int *sx = malloc(sizeof(int) * n1), *sy = malloc(sizeof(int) * n2);
    for (int i = 0; i < n1; i++) sx[i] = (int)rng_below(&rng, nv);
    for (int i = 0; i < n2; i++) sy[i] = (int)rng_below(&rng, nv);
    LossCase lc = {{{.nv = nv, .ld = big, .evecs = phx}, sx, n1}, {{.nv = nv, .ld = big, .evecs = phy}, sy, n2}, eps, iters};
    ParamSet ps;
    params_init(&ps);
    Tensor *c = params_add(&ps, "C", ky, kx);
    for (int i = 0; i < ky * kx; i++) c->data[i] = (i / kx == i % kx) + 0.3 * rng_normal(&rng);
    GradcheckOptions o = gradcheck_default_options();
    o.seed = seed;
    o.eps = 1e-6;
    o.atol = 1e-7;
    o.rtol = 1e-5;
    o.max_entries = sanitizer() ? 10 : 0;
    GradcheckResult res;
    DfmError err;
    dfm_error_clear(&err);
    Tensor *in[1] = {c};
    int rc = gradcheck(loss_fn, in, 1, &lc, o, &res, &err);
    printf("sinkhorn loss gradcheck nv=%d C %dx%d samples %d/%d eps=%g T=%d: %d checked, max abs err %.3g "
           "(worst analytic %.5g)\n",
           nv, ky, kx, n1, n2, eps, iters, res.n_checked, res.max_abs_err, res.worst_analytic);
    if (rc) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(rc, 0);
    double gn = 0;
    for (int i = 0; i < ky * kx; i++) gn += fabs(c->grad[i]);
    assert_true(gn > 1e-6);
    params_free(&ps);
    free(phx), free(mx), free(phy), free(my), free(sx), free(sy);
}

static void test_loss_gradcheck(void **state) {
    (void)state;
    run_loss_gradcheck(50, 6, 6, 12, 15, 0.05, 10, 11);  // the paper's T, a sharper ε
    run_loss_gradcheck(50, 6, 6, 12, 15, 0.5, 10, 12);
    run_loss_gradcheck(50, 6, 6, 12, 15, 0.02, 0, 13);   // T = 0: the row softmax
    run_loss_gradcheck(50, 6, 6, 15, 12, 0.1, 1, 14);
    run_loss_gradcheck(60, 5, 7, 20, 20, 0.1, 30, 15);   // rectangular C (7, 5)
    if (!sanitizer()) run_loss_gradcheck(200, 20, 20, 60, 50, 0.02, 10, 16);
}

// y = x with its vertices permuted, C* = Φ_y⁺ Π Φ_x (diag(±1)): with every vertex in both
// samples, in corresponding order or not, the soft map is the permutation and L vanishes;
// noise on C raises L monotonically.
static void test_permuted_copy(void **state) {
    (void)state;
    const int k = 20;
    BlobShape x, y;
    blob_make(&x, 0.3);
    int nv = x.m.nv, *perm = malloc(sizeof(int) * nv), *all = malloc(sizeof(int) * nv);
    Rng rng;
    rng_seed(&rng, 3);
    blob_permuted_copy(&y, &x, perm, &rng);
    for (int v = 0; v < nv; v++) all[v] = v;
    DfmError err;
    dfm_error_clear(&err);
    FmapBasis bx = {nv, BLOB_KEIG, x.evecs, x.mass, x.evals}, by = {nv, BLOB_KEIG, y.evecs, y.mass, y.evals};
    double cstar[20 * 20], noise[20 * 20];
    assert_int_equal(fmap_C_from_pointmap(cstar, perm, k, k, &bx, &by, &err), 0);
    for (int i = 0; i < k * k; i++) noise[i] = rng_normal(&rng);
    // C* is C_xy (pointmap.h: C_xy = Φ_y⁺ Π_yx Φ_x), so x is the row side of the loss.
    SinkhornShape sx = {{.nv = nv, .ld = BLOB_KEIG, .evecs = x.evecs}, all, nv},
                  sy = {{.nv = nv, .ld = BLOB_KEIG, .evecs = y.evecs}, all, nv};
    Graph g;
    graph_init(&g, 0, 1);
    double sig[] = {0.0, 0.01, 0.03, 0.1, 0.3}, eps[] = {1e-3, 0.02};
    for (int e = 0; e < 2; e++) {
        double prev = -1;
        for (int s = 0; s < 5; s++) {
            real cd[20 * 20];
            for (int i = 0; i < k * k; i++) cd[i] = (real)(cstar[i] + sig[s] * noise[i]);
            Tensor *l = fmap_loss_sinkhorn(&g, graph_const(&g, k, k, cd), &sx, &sy, eps[e], 10);
            if (!l) fail_msg("%s", g.err.msg);
            printf("permuted copy, eps %g, C* + %.2f noise: L = %.4g\n", eps[e], sig[s], l->data[0]);
            if (s == 0 && e == 0) assert_true(l->data[0] < 1e-10);
            if (s > 0) assert_true(l->data[0] > prev * 1.2 && l->data[0] > 1e-6);
            prev = l->data[0];
            graph_reset(&g);
        }
    }
    // C = 0 is no minimum (the fixed side is the plain embedding): L ≈ mean ‖Φ_y(v)‖² ≈ k.
    {
        real c0[20 * 20] = {0};
        Tensor *l0 = fmap_loss_sinkhorn(&g, graph_const(&g, k, k, c0), &sx, &sy, 0.02, 10);
        assert_non_null(l0);
        printf("permuted copy, C = 0: L = %.4g\n", l0->data[0]);
        assert_true(l0->data[0] > 0.5 * k);
        graph_reset(&g);
    }
    // The samples need not be in corresponding order: S_y = all vertices reversed.
    int *rev = malloc(sizeof(int) * nv);
    for (int v = 0; v < nv; v++) rev[v] = nv - 1 - v;
    SinkhornShape sr = {{.nv = nv, .ld = BLOB_KEIG, .evecs = y.evecs}, rev, nv};
    real cd[20 * 20];
    for (int i = 0; i < k * k; i++) cd[i] = (real)cstar[i];
    Tensor *l = fmap_loss_sinkhorn(&g, graph_const(&g, k, k, cd), &sx, &sr, 1e-3, 10);
    assert_non_null(l);
    printf("permuted copy, reversed samples on y: L = %.4g\n", l->data[0]);
    assert_true(l->data[0] < 1e-10);
    free(rev);
    graph_free(&g);
    blob_free(&x), blob_free(&y);
    free(perm), free(all);
}

// fmap_sample_by_mass: frequencies proportional to the masses (within 5 standard deviations of
// the binomial count), a vertex of zero mass never drawn, the same draws from the same seed,
// bad masses refused.
static void test_sample_by_mass(void **state) {
    (void)state;
    enum { NV = 12, N = 240000 };
    double mass[NV], cdf[NV], sum = 0;
    for (int i = 0; i < NV; i++) sum += mass[i] = i == 5 ? 0.0 : 0.25 + (double)(i * i % 7);
    static int idx[N], idx2[N];
    Rng rng;
    rng_seed(&rng, 21);
    assert_int_equal(fmap_sample_by_mass(idx, cdf, mass, NV, N, &rng), N);
    long count[NV] = {0};
    for (int s = 0; s < N; s++) {
        assert_true(idx[s] >= 0 && idx[s] < NV);
        count[idx[s]]++;
    }
    for (int i = 0; i < NV; i++) {
        double p = mass[i] / sum, mean = N * p, sd = sqrt(N * p * (1 - p));
        if (mass[i] == 0) assert_int_equal(count[i], 0);
        else assert_true(fabs((double)count[i] - mean) < 5 * sd);
    }
    rng_seed(&rng, 21);
    assert_int_equal(fmap_sample_by_mass(idx2, cdf, mass, NV, N, &rng), N);
    assert_memory_equal(idx, idx2, sizeof idx);
    // More samples than vertices are fine (with replacement).
    assert_int_equal(fmap_sample_by_mass(idx, cdf, mass, 3, 50, &rng), 50);
    double bad[3] = {1, -1, 1}, zero[3] = {0, 0, 0}, nan3[3] = {1, NAN, 1}, inf3[3] = {1, INFINITY, 1};
    assert_int_equal(fmap_sample_by_mass(idx, cdf, bad, 3, 5, &rng), -1);
    assert_int_equal(fmap_sample_by_mass(idx, cdf, zero, 3, 5, &rng), -1);
    assert_int_equal(fmap_sample_by_mass(idx, cdf, nan3, 3, 5, &rng), -1);
    assert_int_equal(fmap_sample_by_mass(idx, cdf, inf3, 3, 5, &rng), -1);
    assert_int_equal(fmap_sample_by_mass(idx, cdf, mass, NV, 0, &rng), -1);
}

static void test_errors(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 4);
    int nv = 20, k = 4;
    double phi[80], m[20];
    random_basis(phi, m, nv, k, &rng);
    int s[5] = {0, 3, 5, 7, 9}, bad[5] = {0, 3, 5, 7, 20}, one[5] = {2, 2, 2, 2, 2};
    SinkhornShape a = {{.nv = nv, .ld = k, .evecs = phi}, s, 5}, b = {{.nv = nv, .ld = k, .evecs = phi}, bad, 5},
                  o = {{.nv = nv, .ld = k, .evecs = phi}, one, 5};
    real c[16] = {0}, c5[25] = {0};
    for (int i = 0; i < 4; i++) c[i * 5] = 1;
    Graph g;
    graph_init(&g, 0, 1);
    struct {
        const char *expect;
    } cases[] = {{"samples"}, {"eps"}, {"iterations"}, {"eigenvectors"}, {"coincide"}, {"NaN"}};
    for (int t = 0; t < 6; t++) {
        graph_reset(&g);
        real cc[16];
        memcpy(cc, c, sizeof cc);
        if (t == 5) cc[3] = NAN;
        Tensor *tc = t == 3 ? graph_const(&g, 5, 5, c5) : graph_const(&g, 4, 4, cc);
        const SinkhornShape *sx = t == 4 ? &o : &a, *sy = t == 0 ? &b : t == 4 ? &o : &a;
        Tensor *l = fmap_loss_sinkhorn(&g, tc, sx, sy, t == 1 ? 0.0 : 0.1, t == 2 ? -1 : 10);
        assert_null(l);
        printf("error case %d: %s\n", t, g.err.msg);
        assert_non_null(strstr(g.err.msg, cases[t].expect));
    }
    graph_free(&g);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exp),
        cmocka_unit_test(test_sinkhorn_forward),
        cmocka_unit_test(test_sinkhorn_backward),
        cmocka_unit_test(test_loss_gradcheck),
        cmocka_unit_test(test_permuted_copy),
        cmocka_unit_test(test_sample_by_mass),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
