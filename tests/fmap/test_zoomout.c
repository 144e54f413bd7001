// ZoomOut: it keeps an exact map exact (a shape and its vertex-permuted copy), and on a real
// FAUST_r pair it improves a coarse, perturbed initial map (geodesic error before vs after).
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/rng.h"
#include "fmap/axiomatic.h"
#include "fmap/eval.h"
#include "fmap/pointmap.h"
#include "fmap/zoomout.h"
#include "geom/mesh_io.h"
#include "geom/vts_io.h"
#include "test_util.h"

static const char *g_data;
// Under ASan + UBSan (DFM_SANITIZER=1) the eigenbases are smaller (same meshes).
static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

static void test_permuted_copy_stays_exact(void **state) {
    (void)state;
    char p[4096];
    Mesh mx = {0};
    DfmError err = {0};
    assert_int_equal(mesh_read(test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_081.off"), &mx, &err), 0);
    // Permuted copy: vertex v of y is vertex perm[v] of x.
    const int nv = mx.nv;
    int *perm = malloc(sizeof(int) * nv), *inv = malloc(sizeof(int) * nv);
    Rng rng;
    rng_seed(&rng, 7);
    for (int v = 0; v < nv; v++) perm[v] = v;
    rng_shuffle_int(&rng, perm, nv);
    for (int v = 0; v < nv; v++) inv[perm[v]] = v;
    Mesh my = {nv, mx.nf, malloc(sizeof(double) * 3 * nv), malloc(sizeof(int) * 3 * mx.nf)};
    for (int v = 0; v < nv; v++) memcpy(my.verts + 3 * v, mx.verts + 3 * perm[v], sizeof(double) * 3);
    for (int f = 0; f < 3 * mx.nf; f++) my.faces[f] = inv[mx.faces[f]];
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    const int kf = sanitizer() ? 36 : 60;
    sp.k_eig = kf, sp.wks_k = 20;
    AxiomaticShape sx, sy;
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&sx, &mx, &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&sy, &my, &sp, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    double *c0 = malloc(sizeof(double) * 20 * 20), *c = malloc(sizeof(double) * kf * kf);
    int *p2p = malloc(sizeof(int) * nv);
    assert_int_equal(fmap_C_from_pointmap(c0, perm, 20, 20, &bx, &by, &err), 0);
    for (int samples = 0; samples <= 1000; samples += 1000) {
        ZoomOutParams zo = {.k_init = 20, .k_final = kf, .step = 4, .n_samples = samples};
        assert_int_equal(fmap_zoomout(c, p2p, c0, &bx, &by, &zo, &err), 0);
        int wrong = 0;
        for (int v = 0; v < nv; v++) wrong += p2p[v] != perm[v];
        fprintf(stderr, "permuted copy, ZoomOut 20 -> %d (samples %d): %d vertices wrong\n", kf, samples, wrong);
        assert_int_equal(wrong, 0);
        double dev = 0;
        for (int i = 0; i < kf; i++)
            for (int j = 0; j < kf; j++) dev = fmax(dev, fabs(fabs(c[i * kf + j]) - (i == j)));
        assert_true(dev < 1e-3);
    }
    // From the point map as well.
    ZoomOutParams zo = {.k_init = 20, .k_final = 30, .step = 5};
    assert_int_equal(fmap_zoomout_from_pointmap(NULL, p2p, perm, &bx, &by, &zo, &err), 0);
    for (int v = 0; v < nv; v++) assert_int_equal(p2p[v], perm[v]);
    // Bad parameters.
    zo.k_final = kf + 1;
    assert_int_equal(fmap_zoomout(c, p2p, c0, &bx, &by, &zo, &err), -1);
    assert_non_null(strstr(err.msg, "k_final"));
    dfm_error_clear(&err);
    zo.k_final = 30, zo.step = 0;
    assert_int_equal(fmap_zoomout(c, p2p, c0, &bx, &by, &zo, &err), -1);
    assert_non_null(strstr(err.msg, "step"));
    free(c0), free(c), free(p2p), free(perm), free(inv);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
    mesh_free(&mx), mesh_free(&my);
}

// Real pair 082 → 083: the ground-truth functional map at k = 20 with N(0, 0.15²) noise on every entry is a
// poor initial map; ZoomOut 20 → 80 (50 under sanitizers) must improve its geodesic error clearly.
static void test_improves_perturbed_map(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = sanitizer() ? 50 : 80, sp.wks_k = 20;
    AxiomaticShape sx, sy;  // x = target, y = source
    assert_int_equal(fmap_axiomatic_shape_load(&sy, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_082.off"), &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_load(&sx, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_083.off"), &sp, &err), 0);
    int *gy, *gx, ny, nx;
    assert_int_equal(vts_read(test_path(p, sizeof p, g_data, "FAUST_r/corres/tr_reg_082.vts"), sy.ops.nv, &gy, &ny, &err), 0);
    assert_int_equal(vts_read(test_path(p, sizeof p, g_data, "FAUST_r/corres/tr_reg_083.vts"), sx.ops.nv, &gx, &nx, &err), 0);
    int *gt = malloc(sizeof(int) * sy.ops.nv), *p2p0 = malloc(sizeof(int) * sy.ops.nv), *p2p1 = malloc(sizeof(int) * sy.ops.nv);
    assert_int_equal(fmap_gt_pointmap(gt, sy.ops.nv, gy, gx, ny, sx.ops.nv, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    const int k0 = 20;
    double c0[20 * 20];
    assert_int_equal(fmap_C_from_pointmap(c0, gt, k0, k0, &bx, &by, &err), 0);
    Rng rng;
    rng_seed(&rng, 3);
    for (int e = 0; e < k0 * k0; e++) c0[e] += 0.15 * rng_normal(&rng);
    assert_int_equal(fmap_pointmap_from_C(p2p0, c0, k0, k0, &bx, &by, &err), 0);
    ZoomOutParams zo = {.k_init = k0, .k_final = sp.k_eig, .step = 5};
    assert_int_equal(fmap_zoomout(NULL, p2p1, c0, &bx, &by, &zo, &err), 0);
    FmapGeoTable tab;
    assert_int_equal(fmap_geo_table_build(&tab, &sx.mesh, gx, nx, &err), 0);
    double e0, e1;
    assert_int_equal(fmap_eval_pair(NULL, &e0, p2p0, sy.ops.nv, gy, gx, ny, &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e1, p2p1, sy.ops.nv, gy, gx, ny, &tab, &err), 0);
    fprintf(stderr, "082 -> 083: perturbed k=%d map %.3f -> after ZoomOut to %d: %.3f (x100)\n", k0, e0, zo.k_final, e1);
    assert_true(e1 < 0.7 * e0);
    assert_true(e1 < 4.0);
    fmap_geo_table_free(&tab);
    free(gt), free(p2p0), free(p2p1), free(gx), free(gy);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_permuted_copy_stays_exact),
        cmocka_unit_test(test_improves_perturbed_map),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
