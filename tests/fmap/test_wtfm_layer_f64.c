// The Meyer filter bank (wavelet.h) and the WTFM layer op (wtfm_layer.h): the filters'
// Parseval property, supports and hand values; gradient checks of both solves (nf = 1, 2, 5,
// with and without the mask term, P ≥ k and P < k, k < rows); nf = 1 is exactly the plain
// layer; the paper's solve against the unsimplified Σ_s G_y,s C_0 G_x,s; the least-squares
// solve against the plain layer on the stacked filtered features; the exact map of a
// vertex-permuted copy of a mesh (and not of an unrelated pair); clear errors.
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
#include "core/rng.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/pointmap.h"
#include "fmap/spectral.h"
#include "fmap/wavelet.h"
#include "fmap/ops/wtfm_layer.h"
#include "blob_mesh.h"

static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

static void make_evals(double *ev, int k, Rng *rng, double scale) {
    ev[0] = 0.0;
    for (int i = 1; i < k; i++) ev[i] = ev[i - 1] + scale * (0.5 + rng_uniform(rng));
}

// ---- filters ----------------------------------------------------------------------------

static void test_filters(void **state) {
    (void)state;
    DfmError err;
    dfm_error_clear(&err);
    enum { N = 401 };
    double ev[N], g[8 * N];
    for (int i = 0; i < N; i++) ev[i] = 2.5 * i / (N - 1);  // [0, 2.5], λ_max = 2
    for (int nf = 1; nf <= 8; nf++) {
        assert_int_equal(fmap_wavelet_filters(g, ev, N, 2.0, nf, &err), 0);
        double worst = 0;
        for (int i = 0; i < N; i++) {
            double s = 0;
            for (int f = 0; f < nf; f++) {
                assert_true(g[f * N + i] >= 0.0 && g[f * N + i] <= 1.0);
                s += g[f * N + i] * g[f * N + i];
            }
            if (ev[i] <= 2.0) worst = fmax(worst, fabs(s - 1.0));
        }
        printf("nf=%d: max |sum_s g_s^2 - 1| on [0, lambda_max] = %.3g\n", nf, worst);
        assert_true(worst < 1e-14);
        // Kernels s and s' > s + 1 never overlap; each wavelet band spans a factor of 4.
        for (int a = 0; a < nf; a++)
            for (int b = a + 2; b < nf; b++)
                for (int i = 0; i < N; i++) assert_true(g[a * N + i] * g[b * N + i] == 0.0);
    }
    // nf = 1: one kernel, 1 on [0, λ_max].
    assert_int_equal(fmap_wavelet_filters(g, ev, N, 2.0, 1, &err), 0);
    for (int i = 0; ev[i] <= 2.0; i++) assert_true(g[i] == 1.0);
    // Hand values, nf = 2, λ_max = 1: both kernels at scale t = 4/3; at λ = 3/4 the argument is
    // x = 1, ν(1/2) = 1/2, so h = cos(π/4) and ψ = sin(π/4); at λ = 1/2, h = 1 and ψ = 0.
    double e2[2] = {0.5, 0.75}, g2[4];
    assert_int_equal(fmap_wavelet_filters(g2, e2, 2, 1.0, 2, &err), 0);
    assert_true(fabs(g2[0] - 1.0) < 1e-15 && fabs(g2[2] - 0.0) < 1e-15);
    assert_true(fabs(g2[1] - sqrt(0.5)) < 1e-15 && fabs(g2[3] - sqrt(0.5)) < 1e-15);
    // The finest wavelet peaks at λ_max (value 1), the scaling kernel is 1 near 0.
    double e3[2] = {0.0, 1.0}, g3[10];
    assert_int_equal(fmap_wavelet_filters(g3, e3, 2, 1.0, 5, &err), 0);
    assert_true(g3[0] == 1.0 && g3[4 * 2 + 1] == 1.0);
    // Errors.
    assert_int_equal(fmap_wavelet_filters(g, ev, N, 0.0, 3, &err), -1);
    assert_non_null(strstr(err.msg, "lambda_max"));
    dfm_error_clear(&err);
    assert_int_equal(fmap_wavelet_filters(g, ev, N, 1.0, 0, &err), -1);
    assert_non_null(strstr(err.msg, "scales"));
    // The kernel: K[i][j] = Σ_s gy[s][i] gx[s][j].
    double gx[6] = {1, 2, 3, 4, 5, 6}, gy[4] = {1, -1, 2, 0.5}, kern[6];  // nf = 2, kx = 3, ky = 2
    fmap_wavelet_kernel(kern, gx, 3, gy, 2, 2);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) assert_true(kern[i * 3 + j] == gy[i] * gx[j] + gy[2 + i] * gx[3 + j]);
}

// ---- gradient checks ----------------------------------------------------------------------

typedef struct LayerCase {
    int k, rows;
    WtfmLayerOptions opt;
    double *evx, *evy;  // (rows)
    double *wxy, *wyx;  // (k, k) weights of the linear test loss
} LayerCase;

// ℓ = Σ W_xy ⊙ C_xy + Σ W_yx ⊙ C_yx.
static Tensor *layer_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    LayerCase *lc = ctx;
    Tensor *cxy, *cyx;
    if (wtfm_layer_both(g, in[0], in[1], lc->evx, lc->evy, lc->opt, &cxy, &cyx) != 0) return NULL;
    Tensor *w1 = graph_const(g, lc->k, lc->k, lc->wxy);
    Tensor *w2 = graph_const(g, lc->k, lc->k, lc->wyx);
    return ag_add(g, ag_sum(g, ag_mul(g, cxy, w1)), ag_sum(g, ag_mul(g, cyx, w2)));
}

static void run_gradcheck(int k, int p, int rows, WtfmSolve solve, int nf, FmapMaskKind mask, double mu,
                          unsigned long long seed) {
    Rng rng;
    rng_seed(&rng, seed);
    LayerCase lc = {.k = k, .rows = rows, .opt = wtfm_layer_default_options()};
    lc.opt.solve = solve;
    lc.opt.n_scales = nf;
    lc.opt.fm.mask = mask;
    lc.opt.fm.mu = mu;
    lc.opt.fm.k = k == rows ? 0 : k;
    lc.evx = malloc(sizeof(double) * rows), lc.evy = malloc(sizeof(double) * rows);
    lc.wxy = malloc(sizeof(double) * k * k), lc.wyx = malloc(sizeof(double) * k * k);
    make_evals(lc.evx, rows, &rng, 2.0);
    make_evals(lc.evy, rows, &rng, 2.0);
    for (int i = 0; i < k * k; i++) lc.wxy[i] = rng_normal(&rng), lc.wyx[i] = rng_normal(&rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *a = params_add(&ps, "A", rows, p), *b = params_add(&ps, "B", rows, p);
    for (size_t i = 0; i < tensor_numel(a); i++) a->data[i] = rng_normal(&rng), b->data[i] = rng_normal(&rng);
    Tensor *in[2] = {a, b};
    GradcheckOptions o = gradcheck_default_options();
    o.seed = seed;
    o.eps = 1e-5;
    o.atol = 1e-6;
    o.rtol = 1e-4;
    int full = sanitizer() ? 15 : (k >= 30 ? 100 : 200);
    o.max_entries = (int)tensor_numel(a) <= full ? 0 : full;
    GradcheckResult res;
    DfmError err;
    dfm_error_clear(&err);
    int rc = gradcheck(layer_loss, in, 2, &lc, o, &res, &err);
    printf("wtfm_layer gradcheck k=%d P=%d rows=%d solve=%s nf=%d mask=%s mu=%g: %d checked, max abs err %.3g\n", k, p,
           rows, wtfm_solve_name(solve), nf, fmap_mask_name(mask), mu, res.n_checked, res.max_abs_err);
    if (rc != 0) fprintf(stderr, "gradcheck: rc=%d %s\n", rc, err.msg);
    assert_int_equal(rc, 0);
    assert_true(res.n_checked > 0);
    double gnorm = 0;
    for (size_t i = 0; i < tensor_numel(a); i++) gnorm += fabs(a->grad[i]) + fabs(b->grad[i]);
    assert_true(gnorm > 1e-6);
    for (int i = k; i < rows; i++)  // rows past k took no part
        for (int j = 0; j < p; j++) assert_true(a->grad[(size_t)i * p + j] == 0.0 && b->grad[(size_t)i * p + j] == 0.0);
    params_free(&ps);
    free(lc.evx), free(lc.evy), free(lc.wxy), free(lc.wyx);
}

static void test_gradcheck_paper(void **state) {
    (void)state;
    int ks[] = {5, 10, 30, 50};
    for (int t = 0; t < 4; t++) {
        int k = ks[t];
        if (sanitizer() && k > 30) continue;
        run_gradcheck(k, 2 * k + 3, k, WTFM_SOLVE_PAPER, 5, FMAP_MASK_LAPLACIAN, 0.0, 11 + t);  // the paper: μ = 0
        run_gradcheck(k, k / 2 + 1, k, WTFM_SOLVE_PAPER, 5, FMAP_MASK_LAPLACIAN, 1e-2, 21 + t);  // P < k, μ > 0
    }
    run_gradcheck(12, 20, 12, WTFM_SOLVE_PAPER, 2, FMAP_MASK_RESOLVENT, 1.0, 31);
    run_gradcheck(12, 30, 12, WTFM_SOLVE_PAPER, 1, FMAP_MASK_LAPLACIAN, 0.0, 32);
    run_gradcheck(8, 20, 12, WTFM_SOLVE_PAPER, 3, FMAP_MASK_LAPLACIAN, 1e-2, 33);  // k < rows
}

static void test_gradcheck_lstsq(void **state) {
    (void)state;
    int ks[] = {5, 10, 30, 50};
    for (int t = 0; t < 4; t++) {
        int k = ks[t];
        if (sanitizer() && k > 30) continue;
        run_gradcheck(k, 2 * k + 3, k, WTFM_SOLVE_LSTSQ, 5, FMAP_MASK_LAPLACIAN, 0.0, 41 + t);
        run_gradcheck(k, k / 2 + 1, k, WTFM_SOLVE_LSTSQ, 5, FMAP_MASK_LAPLACIAN, 1e-2, 51 + t);
    }
    run_gradcheck(12, 20, 12, WTFM_SOLVE_LSTSQ, 2, FMAP_MASK_RESOLVENT, 1.0, 61);
    run_gradcheck(8, 20, 12, WTFM_SOLVE_LSTSQ, 4, FMAP_MASK_LAPLACIAN, 1e-2, 62);
}

// ---- closed forms against independent computations ----------------------------------------

static double max_abs_diff(const real *a, const real *b, int n) {
    double m = 0;
    for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

// nf = 1: both solves are the plain layer (the single kernel is 1 on the spectrum).
static void test_one_scale_is_plain_layer(void **state) {
    (void)state;
    int k = 20, p = 30;
    Rng rng;
    rng_seed(&rng, 5);
    double evx[20], evy[20], *a = malloc(sizeof(double) * k * p), *b = malloc(sizeof(double) * k * p);
    make_evals(evx, k, &rng, 2.0);
    make_evals(evy, k, &rng, 2.0);
    for (int i = 0; i < k * p; i++) a[i] = rng_normal(&rng), b[i] = rng_normal(&rng);
    Graph g;
    graph_init(&g, 0, 1);
    for (int m = 0; m < 2; m++) {
        FmapLayerOptions fo = fmap_layer_default_options();
        fo.mu = m ? 0.3 : 1e-2;
        fo.mask = m ? FMAP_MASK_RESOLVENT : FMAP_MASK_LAPLACIAN;
        Tensor *c0 = fmap_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, fo);
        for (int s = 0; s < 2; s++) {
            WtfmLayerOptions wo = {.fm = fo, .n_scales = 1, .solve = s ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER};
            Tensor *c1 = wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo);
            assert_non_null(c0);
            assert_non_null(c1);
            double d = max_abs_diff(c0->data, c1->data, k * k);
            printf("nf=1, %s, mask %s: max |C_wtfm - C_plain| = %.3g\n", wtfm_solve_name(wo.solve),
                   fmap_mask_name(fo.mask), d);
            assert_true(d == 0.0);
        }
    }
    graph_free(&g);
    free(a), free(b);
}

// The paper's solve against Σ_s G_y,s C_0 G_x,s (Σ_s G_x,s²)⁻¹ written out with the diagonal
// matrices, C_0 from the plain layer; and it differs from C_0 (the test can fail).
static void test_paper_matches_unsimplified_sum(void **state) {
    (void)state;
    int kx = 24, ky = 20, p = 40, nf = 5;
    Rng rng;
    rng_seed(&rng, 6);
    double evx[24], evy[24], gx[5 * 24], gy[5 * 24];
    double *a = malloc(sizeof(double) * kx * p), *b = malloc(sizeof(double) * ky * p);
    make_evals(evx, kx, &rng, 2.0);
    make_evals(evy, ky, &rng, 2.5);
    for (int i = 0; i < kx * p; i++) a[i] = rng_normal(&rng);
    for (int i = 0; i < ky * p; i++) b[i] = rng_normal(&rng);
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(fmap_wavelet_filters(gx, evx, kx, evx[kx - 1], nf, &err), 0);
    assert_int_equal(fmap_wavelet_filters(gy, evy, ky, evy[ky - 1], nf, &err), 0);
    Graph g;
    graph_init(&g, 0, 1);
    WtfmLayerOptions wo = wtfm_layer_default_options();
    wo.fm.mu = 1e-2;
    Tensor *ta = graph_const(&g, kx, p, a), *tb = graph_const(&g, ky, p, b);
    Tensor *c0 = fmap_layer(&g, ta, tb, evx, evy, wo.fm);
    Tensor *c = wtfm_layer(&g, ta, tb, evx, evy, wo);
    assert_non_null(c0);
    assert_non_null(c);
    double worst = 0, moved = 0;
    for (int i = 0; i < ky; i++)
        for (int j = 0; j < kx; j++) {
            double num = 0, den = 0;
            for (int s = 0; s < nf; s++) {
                num += gy[s * ky + i] * c0->data[i * kx + j] * gx[s * kx + j];
                den += gx[s * kx + j] * gx[s * kx + j];
            }
            worst = fmax(worst, fabs(c->data[i * kx + j] - num / den));
            moved = fmax(moved, fabs(c->data[i * kx + j] - c0->data[i * kx + j]));
        }
    printf("paper solve vs the unsimplified sum: max diff %.3g; max |C - C_0| %.3g\n", worst, moved);
    assert_true(worst < 1e-14);
    assert_true(moved > 1e-2);
    graph_free(&g);
    free(a), free(b);
}

// The least-squares solve is the plain layer on the stacked filtered features
// [G_x,1 A, …, G_x,nf A] (kx, nf·P) and [G_y,1 B, …] (ky, nf·P): Σ_s ‖C G_x,s A − G_y,s B‖²
// is ‖C Â − B̂‖² for them.
static void test_lstsq_matches_stacked_features(void **state) {
    (void)state;
    int k = 18, p = 7, nf = 4;  // P < k: only the stacked features (nf·P = 28 ≥ k) have full rank
    Rng rng;
    rng_seed(&rng, 7);
    double evx[18], evy[18], gx[4 * 18], gy[4 * 18];
    double *a = malloc(sizeof(double) * k * p), *b = malloc(sizeof(double) * k * p);
    double *as = malloc(sizeof(double) * k * p * nf), *bs = malloc(sizeof(double) * k * p * nf);
    make_evals(evx, k, &rng, 2.0);
    make_evals(evy, k, &rng, 2.0);
    for (int i = 0; i < k * p; i++) a[i] = rng_normal(&rng), b[i] = rng_normal(&rng);
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(fmap_wavelet_filters(gx, evx, k, evx[k - 1], nf, &err), 0);
    assert_int_equal(fmap_wavelet_filters(gy, evy, k, evy[k - 1], nf, &err), 0);
    for (int i = 0; i < k; i++)
        for (int s = 0; s < nf; s++)
            for (int j = 0; j < p; j++) {
                as[(size_t)i * nf * p + s * p + j] = gx[s * k + i] * a[i * p + j];
                bs[(size_t)i * nf * p + s * p + j] = gy[s * k + i] * b[i * p + j];
            }
    Graph g;
    graph_init(&g, 0, 1);
    for (int m = 0; m < 2; m++) {
        WtfmLayerOptions wo = wtfm_layer_default_options();
        wo.solve = WTFM_SOLVE_LSTSQ;
        wo.n_scales = nf;
        wo.fm.mu = m ? 1e-2 : 0.0;
        Tensor *c = wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo);
        Tensor *cs = fmap_layer(&g, graph_const(&g, k, nf * p, as), graph_const(&g, k, nf * p, bs), evx, evy, wo.fm);
        assert_non_null(c);
        assert_non_null(cs);
        double d = max_abs_diff(c->data, cs->data, k * k), n = 0;
        for (int i = 0; i < k * k; i++) n = fmax(n, fabs(cs->data[i]));
        printf("lstsq solve vs the plain layer on stacked features (mu=%g): max diff %.3g (|C| %.3g)\n", wo.fm.mu, d, n);
        assert_true(d < 1e-9 * n);
    }
    // With P < k and μ = 0 the paper's solve has no C_0: a clear error.
    WtfmLayerOptions wo = wtfm_layer_default_options();
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo));
    printf("error: %s\n", g.err.msg);
    assert_non_null(strstr(g.err.msg, "not positive definite"));
    graph_free(&g);
    free(a), free(b), free(as), free(bs);
}

// ---- the exact map of an isometric copy ---------------------------------------------------

// y = x with its vertices permuted (vertex v of y is vertex perm[v] of x), its own
// eigensolve; features F_y = F_x[perm]. Then B = C* A exactly with C* = Φ_y⁺ Π Φ_x (diag(±1) up
// to the solver's accuracy) and both solves must return C*, whose point map is the
// permutation. An unrelated pair (a differently bent blob, same features per vertex index)
// is not recovered: the test can fail.
static void test_permuted_copy_exact_map(void **state) {
    (void)state;
    const int k = 30, p = 64;
    BlobShape x, y, z;
    blob_make(&x, 0.3);
    int nv = x.m.nv;
    int *perm = malloc(sizeof(int) * nv), *p2p = malloc(sizeof(int) * nv);
    Rng rng;
    rng_seed(&rng, 8);
    blob_permuted_copy(&y, &x, perm, &rng);
    blob_make(&z, 0.6);
    DfmError err;
    dfm_error_clear(&err);
    double *fx = malloc(sizeof(double) * nv * p), *fy = malloc(sizeof(double) * nv * p);
    for (int i = 0; i < nv * p; i++) fx[i] = rng_normal(&rng);
    for (int v = 0; v < nv; v++) memcpy(fy + (size_t)v * p, fx + (size_t)perm[v] * p, sizeof(double) * p);
    double *a = malloc(sizeof(double) * k * p), *b = malloc(sizeof(double) * k * p), *bz = malloc(sizeof(double) * k * p);
    fmap_spectral_project(a, x.evecs, x.mass, fx, nv, BLOB_KEIG, k, p);
    fmap_spectral_project(b, y.evecs, y.mass, fy, nv, BLOB_KEIG, k, p);
    fmap_spectral_project(bz, z.evecs, z.mass, fx, nv, BLOB_KEIG, k, p);
    FmapBasis bx = {nv, BLOB_KEIG, x.evecs, x.mass, x.evals}, by = {nv, BLOB_KEIG, y.evecs, y.mass, y.evals};
    double cstar[30 * 30];
    assert_int_equal(fmap_C_from_pointmap(cstar, perm, k, k, &bx, &by, &err), 0);
    double spec = 0;
    for (int i = 0; i < k; i++) spec = fmax(spec, fabs(x.evals[i] - y.evals[i]) / (1 + x.evals[i]));
    printf("permuted copy (%d vertices): max relative eigenvalue difference %.3g, lambda_%d = %.1f\n", nv, spec, k - 1,
           x.evals[k - 1]);
    Graph g;
    graph_init(&g, 0, 1);
    for (int s = 0; s < 2; s++) {
        WtfmLayerOptions wo = wtfm_layer_default_options();
        wo.solve = s ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER;
        Tensor *c = wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), x.evals, y.evals, wo);
        if (!c) fail_msg("%s", g.err.msg);
        double d = 0, cd[30 * 30];
        for (int i = 0; i < k * k; i++) d = fmax(d, fabs(c->data[i] - cstar[i])), cd[i] = c->data[i];
        assert_int_equal(fmap_pointmap_from_C(p2p, cd, k, k, &bx, &by, &err), 0);
        int hit = 0;
        for (int v = 0; v < nv; v++) hit += p2p[v] == perm[v];
        printf("%s solve, nf=5: max |C - C*| = %.3g, point map recovers %d of %d vertices\n", wtfm_solve_name(wo.solve),
               d, hit, nv);
        assert_true(d < 1e-8);
        assert_int_equal(hit, nv);
        // The unrelated pair: far from the permutation's map.
        Tensor *cz = wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, bz), x.evals, z.evals, wo);
        assert_non_null(cz);
        double dz = 0;
        for (int i = 0; i < k * k; i++) dz = fmax(dz, fabs(cz->data[i] - cstar[i]));
        printf("%s solve on an unrelated pair: max |C - C*| = %.3g\n", wtfm_solve_name(wo.solve), dz);
        assert_true(dz > 0.1);
        graph_reset(&g);
    }
    graph_free(&g);
    blob_free(&x), blob_free(&y), blob_free(&z);
    free(perm), free(p2p), free(fx), free(fy), free(a), free(b), free(bz);
}

// ---- errors -------------------------------------------------------------------------------

static void test_errors(void **state) {
    (void)state;
    int k = 10, p = 20;
    Rng rng;
    rng_seed(&rng, 9);
    double evx[10], evy[10], zero[10] = {0}, a[200], b[200];
    make_evals(evx, k, &rng, 2.0);
    make_evals(evy, k, &rng, 2.0);
    for (int i = 0; i < k * p; i++) a[i] = rng_normal(&rng), b[i] = rng_normal(&rng);
    Graph g;
    graph_init(&g, 0, 1);
    WtfmLayerOptions wo = wtfm_layer_default_options();
    wo.n_scales = 0;
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo));
    printf("error: %s\n", g.err.msg);
    assert_non_null(strstr(g.err.msg, "wtfm_scales"));
    graph_reset(&g);
    wo.n_scales = 5;
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), zero, evy, wo));
    printf("error: %s\n", g.err.msg);
    assert_non_null(strstr(g.err.msg, "zero spectrum"));
    graph_reset(&g);
    a[5] = NAN;
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo));
    printf("error: %s\n", g.err.msg);
    assert_non_null(strstr(g.err.msg, "NaN"));
    assert_null(ag_sum(&g, NULL));  // sticky
    graph_reset(&g);
    a[5] = 0.1;
    wo.fm.mu = -1;
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo));
    assert_non_null(strstr(g.err.msg, "mu"));
    graph_reset(&g);
    wo.fm.mu = 0;
    wo.solve = (WtfmSolve)7;
    assert_null(wtfm_layer(&g, graph_const(&g, k, p, a), graph_const(&g, k, p, b), evx, evy, wo));
    assert_non_null(strstr(g.err.msg, "solve"));
    graph_free(&g);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_filters),
        cmocka_unit_test(test_one_scale_is_plain_layer),
        cmocka_unit_test(test_paper_matches_unsimplified_sum),
        cmocka_unit_test(test_lstsq_matches_stacked_features),
        cmocka_unit_test(test_permuted_copy_exact_map),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_gradcheck_paper),
        cmocka_unit_test(test_gradcheck_lstsq),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
