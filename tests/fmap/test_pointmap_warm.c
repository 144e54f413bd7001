// The warm-started exact search (fmap_nn_search_warm): the same neighbours as the brute
// force fmap_nn_search for any clusters and any guesses (synthetic rows with near-ties, a
// large offset, exact ties), the same ZoomOut maps on a real FAUST_r pair with and without
// it, the same result with 1 and 2 threads, and clear errors on bad input.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "core/rng.h"
#include "fmap/axiomatic.h"
#include "fmap/nn_search.h"
#include "fmap/pointmap.h"
#include "fmap/zoomout.h"
#include "test_util.h"

static const char *g_data;
static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

// Rows near a smooth curve in R^dim (like a spectral embedding: compact clusters exist),
// plus `offset` on every coordinate; a few near-duplicate and exact-duplicate rows.
static void make_rows(double *r, int n, int dim, double offset, Rng *rng) {
    for (int j = 0; j < n; j++) {
        double s = (double)j / n * 6.0;
        for (int t = 0; t < dim; t++) r[(size_t)j * dim + t] = offset + sin(s * (t + 1)) + 0.05 * rng_normal(rng);
    }
    for (int j = 0; j + 1 < n && j < 30; j += 2)  // row 2j+1 = row 2j + 1e-9 noise
        for (int t = 0; t < dim; t++) r[(size_t)(j + 1) * dim + t] = r[(size_t)j * dim + t] + 1e-9 * rng_normal(rng);
    if (n > 40)  // exact duplicates: ties must go to the smallest index
        for (int t = 0; t < dim; t++) r[(size_t)39 * dim + t] = r[(size_t)35 * dim + t];
}

static void check_same_as_brute(int nq, int nr, int dim, int m, double offset, int guess_kind) {
    Rng rng;
    rng_seed(&rng, (uint64_t)(nq * 131 + nr * 7 + dim + m));
    double *r = malloc(sizeof(double) * nr * dim), *q = malloc(sizeof(double) * nq * dim);
    make_rows(r, nr, dim, offset, &rng);
    // Queries: a reference row plus a small jitter (near-ties at all scales), an exact copy
    // of a duplicated row, or a random point.
    for (int i = 0; i < nq; i++) {
        int src = (int)rng_below(&rng, (uint64_t)nr);
        double jit = i % 4 == 0 ? 0.0 : pow(10.0, -(double)(i % 9));
        if (i % 7 == 0 && nr > 40) src = 35;
        for (int t = 0; t < dim; t++)
            q[(size_t)i * dim + t] = i % 5 == 4 ? offset + rng_normal(&rng) : r[(size_t)src * dim + t] + jit * rng_normal(&rng);
    }
    int *ref = malloc(sizeof(int) * nq), *nn = malloc(sizeof(int) * nq), *guess = malloc(sizeof(int) * nq);
    DfmError err = {0};
    assert_int_equal(fmap_nn_search(ref, NULL, q, nq, dim, r, nr, dim, dim, &err), 0);
    for (int i = 0; i < nq; i++)  // 0: random guesses, 1: the answer's neighbour index, 2: all 0
        guess[i] = guess_kind == 0 ? (int)rng_below(&rng, (uint64_t)nr) : guess_kind == 1 ? (ref[i] + 1) % nr : 0;
    FmapNNClusters cl;
    assert_int_equal(fmap_nn_clusters_build(&cl, r, nr, dim, dim, m, &err), 0);
    assert_true(cl.m >= 1 && cl.m <= m);
    FmapNNWarmStats st;
    assert_int_equal(fmap_nn_search_warm(nn, q, nq, dim, r, nr, dim, dim, &cl, guess, &st, &err), 0);
    int mism = 0;
    for (int i = 0; i < nq; i++) mism += nn[i] != ref[i];
    if (mism) fprintf(stderr, "nq=%d nr=%d dim=%d m=%d offset=%g guess %d: %d mismatches\n", nq, nr, dim, m, offset, guess_kind, mism);
    assert_int_equal(mism, 0);
    // In place (nn aliasing guess).
    memcpy(nn, guess, sizeof(int) * nq);
    assert_int_equal(fmap_nn_search_warm(nn, q, nq, dim, r, nr, dim, dim, &cl, nn, NULL, &err), 0);
    for (int i = 0; i < nq; i++) assert_int_equal(nn[i], ref[i]);
    fmap_nn_clusters_free(&cl);
    free(r), free(q), free(ref), free(nn), free(guess);
}

static void test_warm_matches_brute_force(void **state) {
    (void)state;
    check_same_as_brute(1, 1, 1, 1, 0.0, 0);
    check_same_as_brute(5, 3, 2, 3, 0.0, 2);
    for (int g = 0; g < 3; g++) {
        check_same_as_brute(300, 1200, 3, 60, 0.0, g);
        check_same_as_brute(400, 2000, 40, 100, 0.0, g);
        check_same_as_brute(200, 900, 111, 45, 0.0, g);
        check_same_as_brute(250, 1000, 20, 1, 0.0, g);     // one cluster
        check_same_as_brute(250, 500, 20, 500, 0.0, g);    // one point per cluster
        check_same_as_brute(200, 1100, 20, 50, 100.0, g);  // large offset
    }
}

// Many exact copies: fewer distinct seeds than asked; ties to the smallest index.
static void test_duplicates_and_ties(void **state) {
    (void)state;
    double r[6 * 2] = {1, 1, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0};
    double q[2 * 2] = {0.1, 0.0, 0.9, 1.0};
    int guess[2] = {5, 4}, nn[2];
    FmapNNClusters cl;
    DfmError err = {0};
    assert_int_equal(fmap_nn_clusters_build(&cl, r, 6, 2, 2, 4, &err), 0);
    assert_int_equal(cl.m, 2);  // only two distinct rows
    assert_int_equal(fmap_nn_search_warm(nn, q, 2, 2, r, 6, 2, 2, &cl, guess, NULL, &err), 0);
    assert_int_equal(nn[0], 1);
    assert_int_equal(nn[1], 0);
    fmap_nn_clusters_free(&cl);
}

static void test_warm_bad_input(void **state) {
    (void)state;
    double r[4 * 2] = {0, 0, 1, 0, 0, 1, 1, 1}, q[2] = {0.2, 0.1};
    int nn, guess = 4;
    FmapNNClusters cl;
    DfmError err = {0};
    assert_int_equal(fmap_nn_clusters_build(&cl, r, 4, 2, 2, 5, &err), -1);
    assert_non_null(strstr(err.msg, "m <= n"));
    dfm_error_clear(&err);
    assert_int_equal(fmap_nn_clusters_build(&cl, r, 4, 2, 2, 2, &err), 0);
    assert_int_equal(fmap_nn_search_warm(&nn, q, 1, 2, r, 4, 2, 2, &cl, &guess, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "guess 0 is 4"));
    dfm_error_clear(&err);
    guess = 1;
    assert_int_equal(fmap_nn_search_warm(&nn, q, 1, 2, r, 3, 2, 2, &cl, &guess, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "clusters cover 4"));
    dfm_error_clear(&err);
    q[1] = NAN;
    assert_int_equal(fmap_nn_search_warm(&nn, q, 1, 2, r, 4, 2, 2, &cl, &guess, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "not finite"));
    dfm_error_clear(&err);
    q[1] = 0.1, r[5] = INFINITY;
    assert_int_equal(fmap_nn_search_warm(&nn, q, 1, 2, r, 4, 2, 2, &cl, &guess, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "reference row 2"));
    fmap_nn_clusters_free(&cl);
    dfm_error_clear(&err);
    assert_int_equal(fmap_nn_clusters_build(&cl, r, 4, 2, 2, 2, &err), -1);
    assert_non_null(strstr(err.msg, "row 2 is not finite"));
}

// A real pair (080 → 085, the axiomatic fit): ZoomOut with the warm search gives exactly the
// brute-force maps and functional map, at each thread count (the brute force too), and with
// precomputed clusters.
static void test_zoomout_warm_equals_brute(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    const int kf = sanitizer() ? 40 : 80, k0 = sanitizer() ? 20 : 35;
    sp.k_eig = kf, sp.wks_k = k0;
    AxiomaticShape sx, sy;  // x = target, y = source
    assert_int_equal(fmap_axiomatic_shape_load(&sy, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_080.off"), &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_load(&sx, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_085.off"), &sp, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    AxiomaticParams fp = fmap_axiomatic_defaults();
    fp.k = k0;
    double *c0 = malloc(sizeof(double) * k0 * k0);
    assert_int_equal(fmap_axiomatic_fit(c0, &bx, &by, sx.descr, sy.descr, sx.p, &sx.mesh, &sy.mesh, &fp, &err), 0);
    const int nv = sy.ops.nv;
    int *p_brute = malloc(sizeof(int) * nv), *p_warm = malloc(sizeof(int) * nv), *p_fm = malloc(sizeof(int) * nv);
    double *c_brute = malloc(sizeof(double) * kf * kf), *c_warm = malloc(sizeof(double) * kf * kf);
    ZoomOutParams zo = {.k_init = k0, .k_final = kf, .step = 5, .brute_force = 1};
    const int max_threads = omp_get_max_threads();
    omp_set_num_threads(2);
    assert_int_equal(fmap_zoomout(c_brute, p_brute, c0, &bx, &by, &zo, &err), 0);
    // The brute force itself gives the same maps with 1 thread: the products between the
    // searches do not depend on the thread count (geom/blas_fixed.h; plain OpenBLAS GEMMs
    // did on several kernels, and the maps drifted apart at near-ties).
    omp_set_num_threads(1);
    assert_int_equal(fmap_zoomout(c_warm, p_warm, c0, &bx, &by, &zo, &err), 0);
    assert_memory_equal(p_warm, p_brute, sizeof(int) * nv);
    assert_memory_equal(c_warm, c_brute, sizeof(double) * kf * kf);
    zo.brute_force = 0;
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        assert_int_equal(fmap_zoomout(c_warm, p_warm, c0, &bx, &by, &zo, &err), 0);
        assert_memory_equal(p_warm, p_brute, sizeof(int) * nv);
        assert_memory_equal(c_warm, c_brute, sizeof(double) * kf * kf);
    }
    omp_set_num_threads(max_threads);
    // Starting from the point map of c0 (what fmap_axiomatic_match does), and with clusters
    // built once on the whole stored basis.
    assert_int_equal(fmap_pointmap_from_C(p_fm, c0, k0, k0, &bx, &by, &err), 0);
    FmapNNClusters cl;
    assert_int_equal(fmap_nn_clusters_build(&cl, sx.ops.evecs, sx.ops.nv, sx.ops.k, sx.ops.k, sx.ops.nv / 20, &err), 0);
    zo.clusters_x = &cl;
    memset(p_warm, 0, sizeof(int) * nv);
    assert_int_equal(fmap_zoomout_continue(c_warm, p_warm, c0, p_fm, &bx, &by, &zo, &err), 0);
    assert_memory_equal(p_warm, p_brute, sizeof(int) * nv);
    assert_memory_equal(c_warm, c_brute, sizeof(double) * kf * kf);
    // Sampled ZoomOut: the same with and without the warm search too.
    zo.n_samples = 1000, zo.brute_force = 1, zo.clusters_x = NULL;
    assert_int_equal(fmap_zoomout(NULL, p_brute, c0, &bx, &by, &zo, &err), 0);
    zo.brute_force = 0;
    assert_int_equal(fmap_zoomout(NULL, p_warm, c0, &bx, &by, &zo, &err), 0);
    assert_memory_equal(p_warm, p_brute, sizeof(int) * nv);
    // Bad clusters are refused.
    FmapNNClusters bad = cl;
    bad.n = nv - 1;
    zo.clusters_x = &bad;
    assert_int_equal(fmap_zoomout(NULL, p_warm, c0, &bx, &by, &zo, &err), -1);
    assert_non_null(strstr(err.msg, "clusters_x"));
    fmap_nn_clusters_free(&cl);
    free(c0), free(p_brute), free(p_warm), free(p_fm), free(c_brute), free(c_warm);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
}

int main(void) {
    const struct CMUnitTest synthetic[] = {
        cmocka_unit_test(test_warm_matches_brute_force),
        cmocka_unit_test(test_duplicates_and_ties),
        cmocka_unit_test(test_warm_bad_input),
    };
    int rc = cmocka_run_group_tests(synthetic, NULL, NULL);
    if (rc) return rc;
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest real[] = {
        cmocka_unit_test(test_zoomout_warm_equals_brute),
    };
    return cmocka_run_group_tests(real, NULL, NULL);
}
