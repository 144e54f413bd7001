// DiffusionNet gradient operators (gradX, gradY): exact on linear functions of a plane (up to
// the regulariser, whose effect is bounded), zero on constants, consistent with the true
// tangential gradient on a sphere (converging under refinement), invariant in magnitude under
// rigid motions, and equal to an independent NumPy implementation (tests/geom/ref_diffusionnet_ops.py).
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/npy.h"
#include "core/rng.h"
#include "geom/frames.h"
#include "geom/grad_ops.h"
#include "geom/normals.h"
#include "geom/shapes.h"
#include "test_util.h"

typedef struct Built {
    double *frames;  // (V, 9)
    SparseD gx, gy;  // (V, V)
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

// Gradient of f = a x + b y + c on a jittered plane patch scaled by `scale`; returns the max
// relative error against (a, b) over all vertices (boundary included).
static double plane_linear_error(double scale, int *shrinks) {
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_plane(&m, 12, 10, 0.3, 3, &err), 0);
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, t[3] = {0, 0, 0};
    shapes_transform(&m, R, t, scale);
    Built b;
    build(&b, &m);
    double *f = malloc(sizeof(double) * m.nv), *gx = malloc(sizeof(double) * m.nv), *gy = malloc(sizeof(double) * m.nv);
    const double a = 0.7, c = -1.3;
    for (int v = 0; v < m.nv; v++) f[v] = a * m.verts[3 * v] + c * m.verts[3 * v + 1] + 4.0;
    sparse_matvec(&b.gx, f, gx);
    sparse_matvec(&b.gy, f, gy);
    double worst = 0, gn = sqrt(a * a + c * c);
    *shrinks = 1;
    for (int v = 0; v < m.nv; v++) {
        // Normal +z, so the frame is (x, y, z): the components are (a, c) directly.
        double e = hypot(gx[v] - a, gy[v] - c) / gn;
        if (e > worst) worst = e;
        if (hypot(gx[v], gy[v]) > gn * (1 + 1e-12)) *shrinks = 0;
    }
    free(f);
    free(gx);
    free(gy);
    built_free(&b);
    mesh_free(&m);
    return worst;
}

static void test_plane_linear(void **state) {
    (void)state;
    int shrinks;
    // Spacing 100: ε/λ(EᵀE) ~ 1e-9, so the fit is exact to that.
    double e_big = plane_linear_error(1000.0, &shrinks);
    assert_true(e_big < 1e-8);
    // Unit square, spacing ~0.1: the regulariser shrinks the gradient by about
    // ε/λ_min(EᵀE) ≲ 1e-5 / (0.1² · 0.5) = 2e-3 (corner vertices have 2–3 neighbours).
    double e_unit = plane_linear_error(1.0, &shrinks);
    assert_true(shrinks);
    assert_true(e_unit < 5e-3);
    assert_true(e_unit > 1e-6);  // the regulariser does act: this is not the ε = 0 fit
    print_message("plane: max rel error %.3g (scale 1000), %.3g (unit square)\n", e_big, e_unit);
}

// Rows sum to zero (constants have zero gradient) and the pattern is i ∪ 1-ring, sorted.
static void test_constants_and_pattern(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_torus(&m, 16, 9, 1.0, 0.35, &err), 0);
    Built b;
    build(&b, &m);
    assert_int_equal(b.gx.nnz, m.nv + 2 * (m.nv + m.nf));  // V + 2E, E = V + F (genus 1: V - E + F = 0)
    for (int i = 0; i < m.nv; i++) {
        double sx = 0, sy = 0, ax = 0;
        int has_diag = 0;
        for (int p = b.gx.rowptr[i]; p < b.gx.rowptr[i + 1]; p++) {
            if (p > b.gx.rowptr[i]) assert_true(b.gx.colind[p] > b.gx.colind[p - 1]);
            assert_int_equal(b.gx.colind[p], b.gy.colind[p]);
            if (b.gx.colind[p] == i) has_diag = 1;
            sx += b.gx.val[p];
            sy += b.gy.val[p];
            ax += fabs(b.gx.val[p]);
        }
        assert_true(has_diag);
        assert_int_equal(b.gx.rowptr[i + 1] - b.gx.rowptr[i], 7);  // regular torus grid: 6 neighbours
        assert_true(fabs(sx) <= 1e-12 * ax && fabs(sy) <= 1e-12 * ax);
    }
    built_free(&b);
    mesh_free(&m);
}

// f = z on a sphere of radius 1: the true tangential gradient is e_z − (e_z·n) n with n the
// radial direction. The fitted vector lies in the tangent plane by construction and must
// approach the true one as the mesh is refined.
static double sphere_grad_error(int subdiv) {
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&m, subdiv, 1.0, &err), 0);
    Built b;
    build(&b, &m);
    double *f = malloc(sizeof(double) * m.nv), *gx = malloc(sizeof(double) * m.nv), *gy = malloc(sizeof(double) * m.nv);
    for (int v = 0; v < m.nv; v++) f[v] = m.verts[3 * v + 2];
    sparse_matvec(&b.gx, f, gx);
    sparse_matvec(&b.gy, f, gy);
    double sum = 0;
    for (int v = 0; v < m.nv; v++) {
        const double *fr = b.frames + 9 * v, *p = m.verts + 3 * v;
        double g[3], want[3];
        for (int d = 0; d < 3; d++) g[d] = gx[v] * fr[d] + gy[v] * fr[3 + d];
        // Tangent: orthogonal to the frame normal.
        assert_true(fabs(g[0] * fr[6] + g[1] * fr[7] + g[2] * fr[8]) < 1e-12);
        for (int d = 0; d < 3; d++) want[d] = (d == 2) - p[2] * p[d];
        sum += sqrt((g[0] - want[0]) * (g[0] - want[0]) + (g[1] - want[1]) * (g[1] - want[1]) +
                    (g[2] - want[2]) * (g[2] - want[2]));
    }
    free(f);
    free(gx);
    free(gy);
    built_free(&b);
    int nv = m.nv;
    mesh_free(&m);
    return sum / nv;
}

static void test_sphere_tangent(void **state) {
    (void)state;
    double e3 = sphere_grad_error(3), e4 = sphere_grad_error(4);
    print_message("sphere f=z: mean abs error %.4g (642 v), %.4g (2562 v)\n", e3, e4);
    assert_true(e4 < 0.02);
    assert_true(e4 < 0.6 * e3);  // converges under refinement
}

// Rigid motion: |∇u| per vertex does not change (the frames rotate in-plane).
static void test_rigid_invariance(void **state) {
    (void)state;
    Mesh m = {0}, m2 = {0};
    DfmError err = {0};
    assert_int_equal(shapes_torus(&m, 24, 12, 1.0, 0.4, &err), 0);
    assert_int_equal(mesh_copy(&m2, &m), 0);
    double R[9], t[3] = {0.3, -2.0, 5.0};
    shapes_rotation(R, 0.2, -0.5, 0.8, 1.1);
    shapes_transform(&m2, R, t, 1.0);
    Built b1, b2;
    build(&b1, &m);
    build(&b2, &m2);
    Rng rng;
    rng_seed(&rng, 11);
    double *u = malloc(sizeof(double) * m.nv);
    double *x1 = malloc(sizeof(double) * m.nv), *y1 = malloc(sizeof(double) * m.nv);
    double *x2 = malloc(sizeof(double) * m.nv), *y2 = malloc(sizeof(double) * m.nv);
    for (int v = 0; v < m.nv; v++) u[v] = rng_normal(&rng);
    sparse_matvec(&b1.gx, u, x1);
    sparse_matvec(&b1.gy, u, y1);
    sparse_matvec(&b2.gx, u, x2);
    sparse_matvec(&b2.gy, u, y2);
    int frames_differ = 0;
    for (int v = 0; v < m.nv; v++) {
        double n1 = hypot(x1[v], y1[v]), n2 = hypot(x2[v], y2[v]);
        assert_true(fabs(n1 - n2) <= 1e-9 * (1 + n1));
        if (fabs(x1[v] - x2[v]) > 1e-6) frames_differ = 1;
    }
    assert_true(frames_differ);  // the components did change: the test is not vacuous
    free(u);
    free(x1);
    free(y1);
    free(x2);
    free(y2);
    built_free(&b1);
    built_free(&b2);
    mesh_free(&m);
    mesh_free(&m2);
}

// Against the independent NumPy implementation (frames and dense gradX/gradY).
static void test_against_numpy(void **state) {
    (void)state;
    if (system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") != 0) skip();
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_torus(&m, 9, 7, 1.0, 0.45, &err), 0);
    // Make it irregular so every code path (both frame candidates, uneven rings) is exercised.
    Rng rng;
    rng_seed(&rng, 5);
    for (int i = 0; i < 3 * m.nv; i++) m.verts[i] += 0.05 * (rng_uniform(&rng) - 0.5);
    Built b;
    build(&b, &m);
    char dir[256], pv[300], pf[300], pre[300], cmd[1400], path[400];
    snprintf(dir, sizeof dir, "%s/dfm_test_grad_%ld", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (long)getpid());
    snprintf(cmd, sizeof cmd, "mkdir -p %s", dir);
    assert_int_equal(system(cmd), 0);
    snprintf(pv, sizeof pv, "%s/v.npy", dir);
    snprintf(pf, sizeof pf, "%s/f.npy", dir);
    snprintf(pre, sizeof pre, "%s/ref", dir);
    double *fd = malloc(sizeof(double) * 3 * m.nf);
    for (int i = 0; i < 3 * m.nf; i++) fd[i] = m.faces[i];
    assert_int_equal(npy_write_f64(pv, m.verts, m.nv, 3, &err), 0);
    assert_int_equal(npy_write_f64(pf, fd, m.nf, 3, &err), 0);
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 %s/tests/geom/ref_diffusionnet_ops.py %s %s %s", test_source_dir(), pv,
             pf, pre);
    assert_int_equal(system(cmd), 0);
    double *rf, *rx, *ry;
    int64_t r, c;
    snprintf(path, sizeof path, "%s.frames.npy", pre);
    assert_int_equal(npy_read(path, &rf, &r, &c, NULL, NULL, &err), 0);
    assert_true(r == m.nv && c == 9);
    for (int i = 0; i < 9 * m.nv; i++) assert_true(fabs(rf[i] - b.frames[i]) < 1e-12);
    snprintf(path, sizeof path, "%s.gradX.npy", pre);
    assert_int_equal(npy_read(path, &rx, &r, &c, NULL, NULL, &err), 0);
    snprintf(path, sizeof path, "%s.gradY.npy", pre);
    assert_int_equal(npy_read(path, &ry, &r, &c, NULL, NULL, &err), 0);
    assert_true(r == m.nv && c == m.nv);
    double worst = 0, big = 0;
    for (int i = 0; i < m.nv; i++) {
        double *dx = calloc(m.nv, sizeof(double)), *dy = calloc(m.nv, sizeof(double));
        for (int p = b.gx.rowptr[i]; p < b.gx.rowptr[i + 1]; p++) {
            dx[b.gx.colind[p]] = b.gx.val[p];
            dy[b.gy.colind[p]] = b.gy.val[p];
        }
        for (int j = 0; j < m.nv; j++) {
            worst = fmax(worst, fmax(fabs(dx[j] - rx[(size_t)i * m.nv + j]), fabs(dy[j] - ry[(size_t)i * m.nv + j])));
            big = fmax(big, fabs(rx[(size_t)i * m.nv + j]));
        }
        free(dx);
        free(dy);
    }
    print_message("numpy reference: max abs diff %.3g (max entry %.3g)\n", worst, big);
    assert_true(worst <= 1e-9 * big);
    free(rf);
    free(rx);
    free(ry);
    free(fd);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
    built_free(&b);
    mesh_free(&m);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plane_linear),   cmocka_unit_test(test_constants_and_pattern),
        cmocka_unit_test(test_sphere_tangent), cmocka_unit_test(test_rigid_invariance),
        cmocka_unit_test(test_against_numpy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
