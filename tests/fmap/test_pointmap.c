// Point maps on a real FAUST_r shape and its vertex-permuted copy: the exact functional map
// (from the two independently computed eigenbases and the permutation) is ≈ the identity, and
// its point map recovers the permutation exactly; point map → C → point map round trip; on a
// real pair, the ground-truth map → C → point map stays close to the ground truth.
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
#include "geom/mesh_io.h"
#include "geom/vts_io.h"
#include "test_util.h"

static const char *g_data;
// Under ASan + UBSan (DFM_SANITIZER=1) the eigenbases are smaller (same meshes).
static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

// y = x with vertices permuted: vertex v of y is vertex perm[v] of x.
static void permuted_copy(Mesh *y, int *perm, const Mesh *x, uint64_t seed) {
    Rng rng;
    rng_seed(&rng, seed);
    for (int v = 0; v < x->nv; v++) perm[v] = v;
    rng_shuffle_int(&rng, perm, x->nv);
    int *inv = malloc(sizeof(int) * x->nv);
    for (int v = 0; v < x->nv; v++) inv[perm[v]] = v;
    y->nv = x->nv, y->nf = x->nf;
    y->verts = malloc(sizeof(double) * 3 * x->nv);
    y->faces = malloc(sizeof(int) * 3 * x->nf);
    for (int v = 0; v < x->nv; v++) memcpy(y->verts + 3 * v, x->verts + 3 * perm[v], sizeof(double) * 3);
    for (int f = 0; f < 3 * x->nf; f++) y->faces[f] = inv[x->faces[f]];
    free(inv);
}

static void test_permuted_copy(void **state) {
    (void)state;
    char p[4096];
    Mesh mx = {0}, my = {0};
    DfmError err = {0};
    assert_int_equal(mesh_read(test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_080.off"), &mx, &err), 0);
    int *perm = malloc(sizeof(int) * mx.nv);
    permuted_copy(&my, perm, &mx, 42);
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = sanitizer() ? 30 : 50, sp.wks_k = 20;
    AxiomaticShape sx, sy;
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&sx, &mx, &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&sy, &my, &sp, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    const int k = sanitizer() ? 25 : 40;
    double *c = malloc(sizeof(double) * k * k);
    // The exact map: C_xy = Φ_yᵀ M_y Π_yx Φ_x. Both bases are canonical (signs fixed by the
    // eigensolver), so C is the identity up to the numerical accuracy of the eigenvectors.
    assert_int_equal(fmap_C_from_pointmap(c, perm, k, k, &bx, &by, &err), 0);
    double dev = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) dev = fmax(dev, fabs(fabs(c[i * k + j]) - (i == j)));
    fprintf(stderr, "permuted copy: max | |C_ij| - I_ij | = %.2e (k = %d)\n", dev, k);
    assert_true(dev < 1e-4);
    int *p2p = malloc(sizeof(int) * sy.ops.nv);
    assert_int_equal(fmap_pointmap_from_C(p2p, c, k, k, &bx, &by, &err), 0);
    int wrong = 0;
    for (int v = 0; v < sy.ops.nv; v++) wrong += p2p[v] != perm[v];
    assert_int_equal(wrong, 0);
    // Round trip point map → C → point map, also by least squares (no mass).
    FmapBasis by_ls = by;
    by_ls.mass = NULL;
    assert_int_equal(fmap_C_from_pointmap(c, p2p, k, k, &bx, &by_ls, &err), 0);
    assert_int_equal(fmap_pointmap_from_C(p2p, c, k, k, &bx, &by_ls, &err), 0);
    for (int v = 0; v < sy.ops.nv; v++) wrong += p2p[v] != perm[v];
    assert_int_equal(wrong, 0);
    free(c), free(p2p), free(perm);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
    mesh_free(&mx), mesh_free(&my);
}

// Ground truth of a real pair 080 → 081 → C (k = 60) → point map: the result is a smooth
// version of the ground truth; its geodesic error must stay small (a few ×100 at most).
static void test_gt_round_trip(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = sanitizer() ? 40 : 60, sp.wks_k = 20;
    AxiomaticShape sx, sy;  // x = target 081, y = source 080 (C_xy gives p2p 080 → 081)
    assert_int_equal(fmap_axiomatic_shape_load(&sy, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_080.off"), &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_load(&sx, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_081.off"), &sp, &err), 0);
    int *gy, *gx, ny, nx;
    assert_int_equal(vts_read(test_path(p, sizeof p, g_data, "FAUST_r/corres/tr_reg_080.vts"), sy.ops.nv, &gy, &ny, &err), 0);
    assert_int_equal(vts_read(test_path(p, sizeof p, g_data, "FAUST_r/corres/tr_reg_081.vts"), sx.ops.nv, &gx, &nx, &err), 0);
    assert_int_equal(nx, ny);
    int *gt = malloc(sizeof(int) * sy.ops.nv), *p2p = malloc(sizeof(int) * sy.ops.nv);
    assert_int_equal(fmap_gt_pointmap(gt, sy.ops.nv, gy, gx, ny, sx.ops.nv, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    const int k = sp.k_eig;
    double *c = malloc(sizeof(double) * k * k);
    assert_int_equal(fmap_C_from_pointmap(c, gt, k, k, &bx, &by, &err), 0);
    assert_int_equal(fmap_pointmap_from_C(p2p, c, k, k, &bx, &by, &err), 0);
    FmapGeoTable tab;
    assert_int_equal(fmap_geo_table_build(&tab, &sx.mesh, gx, nx, &err), 0);
    double e_gt, e_rt;
    assert_int_equal(fmap_eval_pair(NULL, &e_gt, gt, sy.ops.nv, gy, gx, ny, &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e_rt, p2p, sy.ops.nv, gy, gx, ny, &tab, &err), 0);
    fprintf(stderr, "080 -> 081: ground-truth map %.3f, through C_gt (k = %d) %.3f (x100)\n", e_gt, k, e_rt);
    assert_true(e_rt > e_gt);
    assert_true(e_rt < 4.0);
    fmap_geo_table_free(&tab);
    free(gt), free(p2p), free(c), free(gx), free(gy);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_permuted_copy),
        cmocka_unit_test(test_gt_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
