// DiffusionNet operators on real FAUST_r shapes (normalised to unit area): frames orthonormal
// and right-handed, gradient rows annihilate constants, the gradient of a linear function
// matches its tangential projection (up to curvature and the regulariser), magnitudes are
// invariant to a rigid motion. (The time of normals + frames + gradX/gradY is measured by
// bench/run operators, its "frames + grad" stage.)
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geom/frames.h"
#include "geom/grad_ops.h"
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/normals.h"
#include "geom/shapes.h"
#include "test_util.h"

static const char *g_data;

typedef struct Built {
    double *frames;
    SparseD gx, gy;
} Built;

static void build(Built *b, const Mesh *m) {
    DfmError err = {0};
    double *nrm = malloc(sizeof(double) * 3 * m->nv);
    b->frames = malloc(sizeof(double) * 9 * m->nv);
    assert_int_equal(geom_vertex_normals(nrm, m, NULL, &err), 0);
    geom_tangent_frames(b->frames, nrm, m->nv);
    assert_int_equal(geom_grad_operators(&b->gx, &b->gy, m, b->frames, &err), 0);
    free(nrm);
}

static void built_free(Built *b) {
    free(b->frames);
    sparse_free(&b->gx);
    sparse_free(&b->gy);
}

// Mean |fitted − exact tangential gradient| / mean |exact| for f = a·x.
static double linear_error(const Mesh *m, const Built *b) {
    const double a[3] = {0.3, -0.8, 0.52};
    int nv = m->nv;
    double *f = calloc(nv, sizeof(double)), *gx = malloc(sizeof(double) * nv), *gy = malloc(sizeof(double) * nv);
    for (int v = 0; v < nv; v++) f[v] = a[0] * m->verts[3 * v] + a[1] * m->verts[3 * v + 1] + a[2] * m->verts[3 * v + 2];
    sparse_matvec(&b->gx, f, gx);
    sparse_matvec(&b->gy, f, gy);
    double err_sum = 0, norm_sum = 0;
    for (int v = 0; v < nv; v++) {
        const double *fr = b->frames + 9 * v;
        double ax = a[0] * fr[0] + a[1] * fr[1] + a[2] * fr[2], ay = a[0] * fr[3] + a[1] * fr[4] + a[2] * fr[5];
        err_sum += hypot(gx[v] - ax, gy[v] - ay);
        norm_sum += hypot(ax, ay);
    }
    free(f);
    free(gx);
    free(gy);
    return err_sum / norm_sum;
}

static void test_faust_operators(void **state) {
    (void)state;
    char p[1024];
    snprintf(p, sizeof p, "%s/FAUST_r/off/tr_reg_000.off", g_data);
    Mesh m = {0}, m2 = {0};
    DfmError err = {0};
    if (mesh_read(p, &m, &err)) fail_msg("%s", err.msg);
    assert_int_equal(mesh_normalize(&m, NULL, &err), 0);
    Built b;
    build(&b, &m);
    int nv = m.nv;
    for (int v = 0; v < nv; v++) {
        const double *x = b.frames + 9 * v, *y = x + 3, *n = x + 6;
        double cx = x[1] * y[2] - x[2] * y[1], cy = x[2] * y[0] - x[0] * y[2], cz = x[0] * y[1] - x[1] * y[0];
        assert_true(fabs(cx * n[0] + cy * n[1] + cz * n[2] - 1) < 1e-12);
        assert_true(fabs(x[0] * y[0] + x[1] * y[1] + x[2] * y[2]) < 1e-12);
        double sx = 0, sy = 0, ax = 0;
        for (int q = b.gx.rowptr[v]; q < b.gx.rowptr[v + 1]; q++) {
            sx += b.gx.val[q];
            sy += b.gy.val[q];
            ax += fabs(b.gx.val[q]) + fabs(b.gy.val[q]);
        }
        assert_true(fabs(sx) + fabs(sy) <= 1e-12 * ax);
    }
    // f = a·x: fitted tangent gradient vs the projection of a onto the tangent plane.
    double rel = linear_error(&m, &b), rel10;
    {
        // Ten times larger: the regulariser's shrinkage (≈ 2ε/(n h²), ~1.5% at unit area) drops
        // 100-fold, what remains is the discretisation on a curved surface.
        Mesh big = {0};
        assert_int_equal(mesh_copy(&big, &m), 0);
        double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, z[3] = {0, 0, 0};
        shapes_transform(&big, I, z, 10.0);
        Built bb;
        build(&bb, &big);
        rel10 = linear_error(&big, &bb);
        built_free(&bb);
        mesh_free(&big);
    }
    const double a[3] = {0.3, -0.8, 0.52};
    double *f = malloc(sizeof(double) * nv), *gx = malloc(sizeof(double) * nv), *gy = malloc(sizeof(double) * nv);
    for (int v = 0; v < nv; v++) f[v] = a[0] * m.verts[3 * v] + a[1] * m.verts[3 * v + 1] + a[2] * m.verts[3 * v + 2];
    sparse_matvec(&b.gx, f, gx);
    sparse_matvec(&b.gy, f, gy);
    // Rigid motion: the same magnitudes.
    assert_int_equal(mesh_copy(&m2, &m), 0);
    double R[9], t[3] = {0.1, 0.2, 0.3};
    shapes_rotation(R, 0.3, 0.9, -0.2, 2.2);
    shapes_transform(&m2, R, t, 1.0);
    Built b2;
    build(&b2, &m2);
    double *hx = malloc(sizeof(double) * nv), *hy = malloc(sizeof(double) * nv), worst = 0;
    sparse_matvec(&b2.gx, f, hx);  // f as a vertex function (carried along with the vertices)
    sparse_matvec(&b2.gy, f, hy);
    for (int v = 0; v < nv; v++) worst = fmax(worst, fabs(hypot(gx[v], gy[v]) - hypot(hx[v], hy[v])));
    print_message("tr_reg_000 V=%d: linear-function gradient mean rel error %.2f%% (unit area), %.2f%% (x10); "
                  "rigid-motion magnitude change %.2g\n",
                  nv, 100 * rel, 100 * rel10, worst);
    assert_true(rel < 0.08);
    assert_true(rel10 < rel);
    assert_true(worst < 1e-9);
    free(f);
    free(gx);
    free(gy);
    free(hx);
    free(hy);
    built_free(&b);
    built_free(&b2);
    mesh_free(&m);
    mesh_free(&m2);
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_faust_operators)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
