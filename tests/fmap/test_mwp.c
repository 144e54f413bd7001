// MWP point-map refinement (mwp.h): on a vertex-permuted copy of a mesh it turns a noisy map
// (a third of the vertices sent to a random vertex) into the exact permutation and stops
// once the map is stable; with one scale it is the plain map/point-map iteration, with five
// it differs; every filtered map is the unsimplified Σ_s G_y,s C_Π G_x,s; clear errors.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "blob_mesh.h"
#include "fmap/mwp.h"
#include "fmap/pointmap.h"
#include "fmap/wavelet.h"

static BlobShape g_x, g_y;
static int *g_perm;

static int setup(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 21);
    blob_make(&g_x, 0.3);
    g_perm = malloc(sizeof(int) * g_x.m.nv);
    blob_permuted_copy(&g_y, &g_x, g_perm, &rng);
    return 0;
}

static int teardown(void **state) {
    (void)state;
    blob_free(&g_x), blob_free(&g_y);
    free(g_perm);
    return 0;
}

static void test_recovers_permutation(void **state) {
    (void)state;
    int nv = g_x.m.nv;
    FmapBasis bx = {nv, BLOB_KEIG, g_x.evecs, g_x.mass, g_x.evals}, by = {nv, BLOB_KEIG, g_y.evecs, g_y.mass, g_y.evals};
    int *init = malloc(sizeof(int) * nv), *p2p = malloc(sizeof(int) * nv);
    Rng rng;
    rng_seed(&rng, 5);
    int wrong0 = 0;
    for (int v = 0; v < nv; v++) {
        init[v] = rng_uniform(&rng) < 1.0 / 3 ? (int)rng_below(&rng, nv) : g_perm[v];
        wrong0 += init[v] != g_perm[v];
    }
    DfmError err;
    dfm_error_clear(&err);
    MwpParams p = fmap_mwp_defaults();
    p.k = 30;
    p.iters = 20;
    int done = 0;
    double c[30 * 30];
    assert_int_equal(fmap_mwp_refine(c, p2p, init, &bx, &by, &p, &done, &err), 0);
    int wrong = 0;
    for (int v = 0; v < nv; v++) wrong += p2p[v] != g_perm[v];
    printf("MWP k=30 nf=5: %d of %d vertices wrong before, %d after %d iterations\n", wrong0, nv, wrong, done);
    assert_true(wrong0 > nv / 4);
    assert_int_equal(wrong, 0);
    assert_true(done < p.iters);  // stopped when stable
    // The last map is C* = Φ_y⁺ Π Φ_x (diag(±1)) up to the solver's accuracy: |C_ii| ≈ 1.
    for (int i = 0; i < 30; i++) assert_true(fabs(fabs(c[i * 30 + i]) - 1) < 1e-6);
    // In place (p2p_yx == p2p_yx_init) gives the same.
    memcpy(p2p, init, sizeof(int) * nv);
    assert_int_equal(fmap_mwp_refine(NULL, p2p, p2p, &bx, &by, &p, NULL, &err), 0);
    for (int v = 0; v < nv; v++) assert_int_equal(p2p[v], g_perm[v]);
    free(init), free(p2p);
}

// One filtered map: the refinement's C after one iteration is (C_Π ∘ K_yx) ⊘ d_x, checked
// against Σ_s g_s(λ^y_i) C_Π[i][j] g_s(λ^x_j) / Σ_s g_s(λ^x_j)² written out; nf = 1 leaves C_Π.
static void test_one_iteration_is_the_filtered_map(void **state) {
    (void)state;
    int nv = g_x.m.nv, k = 20;
    FmapBasis bx = {nv, BLOB_KEIG, g_x.evecs, g_x.mass, g_x.evals}, by = {nv, BLOB_KEIG, g_y.evecs, g_y.mass, g_y.evals};
    int *init = malloc(sizeof(int) * nv), *p2p = malloc(sizeof(int) * nv);
    Rng rng;
    rng_seed(&rng, 6);
    for (int v = 0; v < nv; v++) init[v] = (int)rng_below(&rng, nv);  // a random map: C_Π is dense
    DfmError err;
    dfm_error_clear(&err);
    double cp[20 * 20], c[20 * 20], gx[5 * 20], gy[5 * 20];
    assert_int_equal(fmap_C_from_pointmap(cp, init, k, k, &bx, &by, &err), 0);
    assert_int_equal(fmap_wavelet_filters(gx, g_x.evals, k, g_x.evals[k - 1], 5, &err), 0);
    assert_int_equal(fmap_wavelet_filters(gy, g_y.evals, k, g_y.evals[k - 1], 5, &err), 0);
    for (int nf = 1; nf <= 5; nf += 4) {
        MwpParams p = fmap_mwp_defaults();
        p.k = k, p.n_scales = nf, p.iters = 1;
        assert_int_equal(fmap_mwp_refine(c, p2p, init, &bx, &by, &p, NULL, &err), 0);
        double worst = 0, moved = 0;
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                double num = 0, den = 0;
                for (int s = 0; s < 5; s++) {
                    double a = nf == 1 ? 1 : gy[s * k + i], b = nf == 1 ? 1 : gx[s * k + j];
                    num += a * cp[i * k + j] * b, den += b * b;
                    if (nf == 1) break;
                }
                worst = fmax(worst, fabs(c[i * k + j] - num / den));
                moved = fmax(moved, fabs(c[i * k + j] - cp[i * k + j]));
            }
        printf("nf=%d: max |C - filtered C_P| %.3g, max |C - C_P| %.3g\n", nf, worst, moved);
        assert_true(worst < 1e-13);
        if (nf == 1) assert_true(moved == 0.0);
        else assert_true(moved > 1e-3);
    }
    free(init), free(p2p);
}

static void test_errors(void **state) {
    (void)state;
    int nv = g_x.m.nv;
    FmapBasis bx = {nv, BLOB_KEIG, g_x.evecs, g_x.mass, g_x.evals}, by = {nv, BLOB_KEIG, g_y.evecs, g_y.mass, g_y.evals};
    FmapBasis nomass = by;
    nomass.mass = NULL;
    int *init = calloc((size_t)nv, sizeof(int)), *p2p = malloc(sizeof(int) * nv);
    DfmError err;
    MwpParams p = fmap_mwp_defaults();  // k = 100 > 40 eigenpairs
    dfm_error_clear(&err);
    assert_int_equal(fmap_mwp_refine(NULL, p2p, init, &bx, &by, &p, NULL, &err), -1);
    printf("error: %s\n", err.msg);
    assert_non_null(strstr(err.msg, "k=100"));
    p.k = 20;
    dfm_error_clear(&err);
    assert_int_equal(fmap_mwp_refine(NULL, p2p, init, &bx, &nomass, &p, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "mass"));
    init[7] = nv;
    dfm_error_clear(&err);
    assert_int_equal(fmap_mwp_refine(NULL, p2p, init, &bx, &by, &p, NULL, &err), -1);
    printf("error: %s\n", err.msg);
    assert_non_null(strstr(err.msg, "entry 7"));
    init[7] = 0;
    p.iters = 0;
    dfm_error_clear(&err);
    assert_int_equal(fmap_mwp_refine(NULL, p2p, init, &bx, &by, &p, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "iters"));
    free(init), free(p2p);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_permutation),
        cmocka_unit_test(test_one_iteration_is_the_filtered_map),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
