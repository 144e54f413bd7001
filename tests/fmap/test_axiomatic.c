// The axiomatic FM fit: its solution is the minimiser of the energy written out directly in
// this test (gradient ≈ 0, and no perturbation lowers the energy), for the separable case and
// the coupled one (descriptor commutativity + orientation); orientation operators change sign
// under a mirror; bad input.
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
#include "geom/shapes.h"

typedef struct Fixture {
    AxiomaticShape sx, sy;
    double *fx, *fy;  // (V, P) descriptors
    int p;
} Fixture;

static const int K = 12;

static void make_fixture(Fixture *fx) {
    DfmError err = {0};
    Mesh a = {0}, b = {0};
    assert_int_equal(shapes_icosphere(&a, 2, 1.0, &err), 0);
    assert_int_equal(mesh_copy(&b, &a), 0);
    for (int v = 0; v < b.nv; v++) b.verts[3 * v] *= 1.3, b.verts[3 * v + 2] *= 0.8;  // an ellipsoid
    AxiomaticShapeParams sp = {.k_eig = 20, .n_wks = 10, .wks_k = 20, .descr_step = 1};
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&fx->sx, &a, &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_from_mesh(&fx->sy, &b, &sp, &err), 0);
    // Smooth asymmetric descriptors: polynomials of the (normalised) coordinates.
    fx->p = 6;
    const Mesh *ms[2] = {&fx->sx.mesh, &fx->sy.mesh};
    double **out[2] = {&fx->fx, &fx->fy};
    for (int s = 0; s < 2; s++) {
        const Mesh *m = ms[s];
        double *f = malloc(sizeof(double) * m->nv * fx->p);
        for (int v = 0; v < m->nv; v++) {
            const double *q = m->verts + 3 * v;
            double d[6] = {2 + q[0], 2 + q[1] + 0.3 * q[0], 2 + q[2], 1 + q[0] * q[1] + q[2], 3 + q[0] * q[2], 1 + q[1] * q[1]};
            memcpy(f + v * fx->p, d, sizeof d);
        }
        *out[s] = f;
    }
    mesh_free(&a), mesh_free(&b);
}

static void free_fixture(Fixture *fx) {
    fmap_axiomatic_shape_free(&fx->sx), fmap_axiomatic_shape_free(&fx->sy);
    free(fx->fx), free(fx->fy);
}

// Direct implementation of the energy's pieces, independent of axiomatic.c.
static void project(double *a, const AxiomaticShape *s, const double *f, int p, int k) {  // a (k, p)
    // normalised columns, then Φᵀ M f
    for (int c = 0; c < p; c++) {
        double n = 0;
        for (int v = 0; v < s->ops.nv; v++) n += s->ops.mass[v] * f[v * p + c] * f[v * p + c];
        n = sqrt(n);
        for (int i = 0; i < k; i++) {
            double acc = 0;
            for (int v = 0; v < s->ops.nv; v++) acc += s->ops.evecs[v * s->ops.k + i] * s->ops.mass[v] * f[v * p + c] / n;
            a[i * p + c] = acc;
        }
    }
}
static void mult_op(double *x, const AxiomaticShape *s, const double *f, int p, int c, int k) {
    double n = 0;
    for (int v = 0; v < s->ops.nv; v++) n += s->ops.mass[v] * f[v * p + c] * f[v * p + c];
    n = sqrt(n);
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            double acc = 0;
            for (int v = 0; v < s->ops.nv; v++) acc += s->ops.evecs[v * s->ops.k + i] * s->ops.mass[v] * f[v * p + c] / n * s->ops.evecs[v * s->ops.k + j];
            x[i * k + j] = acc;
        }
}
static void matmul(double *c, const double *a, const double *b, int n, int m, int q) {  // (n,m)(m,q)
    for (int i = 0; i < n; i++)
        for (int j = 0; j < q; j++) {
            double s = 0;
            for (int t = 0; t < m; t++) s += a[i * m + t] * b[t * q + j];
            c[i * q + j] = s;
        }
}

typedef struct Energy {
    int k, p, nops;
    double *a, *b, *d;       // (k, p), (k, p), (k, k)
    double *xo, *yo, *w;     // (nops, k, k), weights
    double w_d;
} Energy;

// E(C) and its gradient g (k, k).
static double energy(const Energy *e, const double *c, double *g) {
    const int k = e->k, p = e->p;
    double *r = malloc(sizeof(double) * k * (p > k ? p : k)), *t1 = malloc(sizeof(double) * k * k),
           *t2 = malloc(sizeof(double) * k * k);
    double en = 0;
    memset(g, 0, sizeof(double) * k * k);
    matmul(r, c, e->a, k, k, p);  // C A − B
    for (int i = 0; i < k * p; i++) r[i] -= e->b[i], en += e->w_d * r[i] * r[i];
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            double s = 0;
            for (int q = 0; q < p; q++) s += r[i * p + q] * e->a[j * p + q];
            g[i * k + j] += 2 * e->w_d * s;
        }
    for (int i = 0; i < k * k; i++) en += e->d[i] * c[i] * c[i], g[i] += 2 * e->d[i] * c[i];
    for (int f = 0; f < e->nops; f++) {
        const double *x = e->xo + f * k * k, *y = e->yo + f * k * k;
        matmul(t1, c, x, k, k, k);
        matmul(t2, y, c, k, k, k);
        for (int i = 0; i < k * k; i++) r[i] = t1[i] - t2[i], en += e->w[f] * r[i] * r[i];
        // ∂/∂C ‖C X − Y C‖² = 2 (R Xᵀ − Yᵀ R)
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                double s = 0;
                for (int t = 0; t < k; t++) s += r[i * k + t] * x[j * k + t] - y[t * k + i] * r[t * k + j];
                g[i * k + j] += 2 * e->w[f] * s;
            }
    }
    free(r), free(t1), free(t2);
    return en;
}

static void check_minimiser(Fixture *fx, AxiomaticParams prm) {
    const int k = prm.k, p = fx->p;
    DfmError err = {0};
    FmapBasis bx = fmap_axiomatic_basis(&fx->sx), by = fmap_axiomatic_basis(&fx->sy);
    double *c = malloc(sizeof(double) * k * k);
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, fx->fx, fx->fy, p, &fx->sx.mesh, &fx->sy.mesh, &prm, &err), 0);
    Energy e = {k, p, 0, malloc(sizeof(double) * k * p), malloc(sizeof(double) * k * p), malloc(sizeof(double) * k * k),
                malloc(sizeof(double) * 2 * p * k * k), malloc(sizeof(double) * 2 * p * k * k), malloc(sizeof(double) * 2 * p),
                prm.w_descr};
    project(e.a, &fx->sx, fx->fx, p, k);
    project(e.b, &fx->sy, fx->fy, p, k);
    double ds = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            double d = fx->sy.ops.evals[i] - fx->sx.ops.evals[j];
            e.d[i * k + j] = d * d, ds += d * d;
        }
    for (int i = 0; i < k * k; i++) e.d[i] *= prm.w_lap / ds;
    if (prm.w_dcomm > 0)
        for (int f = 0; f < p; f++, e.nops++) {
            mult_op(e.xo + e.nops * k * k, &fx->sx, fx->fx, p, f, k);
            mult_op(e.yo + e.nops * k * k, &fx->sy, fx->fy, p, f, k);
            e.w[e.nops] = prm.w_dcomm;
        }
    if (prm.w_orient > 0) {
        double *ox = malloc(sizeof(double) * p * k * k), *oy = malloc(sizeof(double) * p * k * k);
        // of the descriptors scaled to unit L2 norm, as the fit does
        double *nx = malloc(sizeof(double) * fx->sx.ops.nv * p), *ny = malloc(sizeof(double) * fx->sy.ops.nv * p);
        const AxiomaticShape *sh[2] = {&fx->sx, &fx->sy};
        const double *src[2] = {fx->fx, fx->fy};
        double *dst[2] = {nx, ny};
        for (int s = 0; s < 2; s++)
            for (int c = 0; c < p; c++) {
                double n = 0;
                for (int v = 0; v < sh[s]->ops.nv; v++) n += sh[s]->ops.mass[v] * src[s][v * p + c] * src[s][v * p + c];
                for (int v = 0; v < sh[s]->ops.nv; v++) dst[s][v * p + c] = src[s][v * p + c] / sqrt(n);
            }
        assert_int_equal(fmap_orientation_operators(ox, &bx, &fx->sx.mesh, nx, p, k, &err), 0);
        assert_int_equal(fmap_orientation_operators(oy, &by, &fx->sy.mesh, ny, p, k, &err), 0);
        free(nx), free(ny);
        for (int f = 0; f < p; f++, e.nops++) {
            for (int i = 0; i < k; i++)  // the fit uses the antisymmetric part (axiomatic.h)
                for (int j = 0; j < k; j++) {
                    e.xo[e.nops * k * k + i * k + j] = 0.5 * (ox[f * k * k + i * k + j] - ox[f * k * k + j * k + i]);
                    e.yo[e.nops * k * k + i * k + j] = 0.5 * (oy[f * k * k + i * k + j] - oy[f * k * k + j * k + i]);
                }
            e.w[e.nops] = prm.w_orient;
        }
        free(ox), free(oy);
        // Relative weight: w_orient · E_other(I) / E_orient(I) (axiomatic.h).
        double en = 0, eo = 0;
        for (int i = 0; i < k * p; i++) en += prm.w_descr * (e.a[i] - e.b[i]) * (e.a[i] - e.b[i]);
        for (int i = 0; i < k; i++) en += e.d[i * k + i];
        for (int f = 0; f < e.nops; f++)
            for (int i = 0; i < k * k; i++) {
                double d = e.xo[f * k * k + i] - e.yo[f * k * k + i];
                if (f < e.nops - p) en += e.w[f] * d * d;
                else eo += d * d;
            }
        for (int f = e.nops - p; f < e.nops; f++) e.w[f] = prm.w_orient * en / eo;
    }
    // The same fit from per-shape precomputed operators gives the same map.
    {
        AxiomaticOps ox, oy;
        assert_int_equal(fmap_axiomatic_ops_build(&ox, &bx, fx->fx, p, k, &fx->sx.mesh, &err), 0);
        assert_int_equal(fmap_axiomatic_ops_build(&oy, &by, fx->fy, p, k, &fx->sy.mesh, &err), 0);
        double *c3 = malloc(sizeof(double) * k * k);
        assert_int_equal(fmap_axiomatic_fit_ops(c3, &bx, &by, &ox, &oy, &prm, &err), 0);
        for (int i = 0; i < k * k; i++) assert_true(fabs(c3[i] - c[i]) <= 1e-12 * (1 + fabs(c[i])));
        AxiomaticParams wrong = prm;
        wrong.k = k - 1;
        assert_int_equal(fmap_axiomatic_fit_ops(c3, &bx, &by, &ox, &oy, &wrong, &err), -1);
        assert_non_null(strstr(err.msg, "operators built for k="));
        dfm_error_clear(&err);
        free(c3);
        fmap_axiomatic_ops_free(&ox), fmap_axiomatic_ops_free(&oy);
    }
    double *g = malloc(sizeof(double) * k * k), *z = calloc(k * k, sizeof(double)), *c2 = malloc(sizeof(double) * k * k);
    double e0 = energy(&e, z, g), g0 = 0, g1 = 0;
    for (int i = 0; i < k * k; i++) g0 += g[i] * g[i];
    double e1 = energy(&e, c, g);
    for (int i = 0; i < k * k; i++) g1 += g[i] * g[i];
    fprintf(stderr, "k=%d dcomm=%g orient=%g: E(0)=%.4e E(C*)=%.4e |grad(C*)|/|grad(0)| = %.2e\n", k, prm.w_dcomm,
            prm.w_orient, e0, e1, sqrt(g1 / g0));
    assert_true(e1 < e0);
    assert_true(sqrt(g1 / g0) < 1e-7);
    Rng rng;
    rng_seed(&rng, 5);
    for (int trial = 0; trial < 5; trial++) {
        for (int i = 0; i < k * k; i++) c2[i] = c[i] + 1e-3 * rng_normal(&rng);
        assert_true(energy(&e, c2, g) >= e1);
    }
    free(g), free(z), free(c2), free(c);
    free(e.a), free(e.b), free(e.d), free(e.xo), free(e.yo), free(e.w);
}

static void test_minimiser(void **state) {
    (void)state;
    Fixture fx;
    make_fixture(&fx);
    AxiomaticParams prm = fmap_axiomatic_defaults();
    prm.k = K;
    prm.w_dcomm = 0, prm.w_orient = 0;  // separable
    check_minimiser(&fx, prm);
    prm.w_dcomm = 1.0;  // coupled
    check_minimiser(&fx, prm);
    prm.w_orient = 0.5;
    check_minimiser(&fx, prm);
    prm.w_dcomm = 0, prm.w_lap = 1.0;
    check_minimiser(&fx, prm);
    free_fixture(&fx);
}

static void test_orientation_mirror(void **state) {
    (void)state;
    Fixture fx;
    make_fixture(&fx);
    DfmError err = {0};
    // Mirror x → −x with faces reversed (outward normals stay outward): orientation-reversing,
    // and intrinsically identical (same Laplacian, same Φ, same descriptors).
    Mesh mir = {0};
    assert_int_equal(mesh_copy(&mir, &fx.sx.mesh), 0);
    for (int v = 0; v < mir.nv; v++) mir.verts[3 * v] = -mir.verts[3 * v];
    for (int f = 0; f < mir.nf; f++) {
        int t = mir.faces[3 * f + 1];
        mir.faces[3 * f + 1] = mir.faces[3 * f + 2], mir.faces[3 * f + 2] = t;
    }
    const int k = K, p = fx.p;
    FmapBasis bx = fmap_axiomatic_basis(&fx.sx);
    double *o = malloc(sizeof(double) * p * k * k), *om = malloc(sizeof(double) * p * k * k);
    assert_int_equal(fmap_orientation_operators(o, &bx, &fx.sx.mesh, fx.fx, p, k, &err), 0);
    assert_int_equal(fmap_orientation_operators(om, &bx, &mir, fx.fx, p, k, &err), 0);
    double mx = 0, dev = 0, asym = 0;
    for (int f = 0; f < p; f++)
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                const double *of = o + f * k * k;
                mx = fmax(mx, fabs(of[i * k + j]));
                dev = fmax(dev, fabs(of[i * k + j] + om[f * k * k + i * k + j]));
                asym = fmax(asym, fabs(of[i * k + j] + of[j * k + i]));
            }
    fprintf(stderr, "orientation operators: max |O| %.3e, max |O + O_mirror| %.2e, max |O + O^T| %.2e\n", mx, dev, asym);
    assert_true(mx > 1e-3);
    assert_true(dev < 1e-10 * mx);
    assert_true(asym < 1e-10 * mx);  // antisymmetric, as in the continuum (J∇f is divergence-free)
    // Bad input: a mesh of another size, bad k.
    Mesh small = {0};
    assert_int_equal(shapes_icosphere(&small, 1, 1.0, &err), 0);
    assert_int_equal(fmap_orientation_operators(o, &bx, &small, fx.fx, p, k, &err), -1);
    assert_non_null(strstr(err.msg, "vertices"));
    mesh_free(&small), mesh_free(&mir);
    free(o), free(om);
    free_fixture(&fx);
}

static void test_bad_input(void **state) {
    (void)state;
    Fixture fx;
    make_fixture(&fx);
    DfmError err = {0};
    FmapBasis bx = fmap_axiomatic_basis(&fx.sx), by = fmap_axiomatic_basis(&fx.sy);
    double c[30 * 30];
    AxiomaticParams prm = fmap_axiomatic_defaults();
    prm.w_orient = 0;  // no meshes passed below
    prm.k = 25;        // more than the 20 eigenpairs stored
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, fx.fx, fx.fy, fx.p, NULL, NULL, &prm, &err), -1);
    assert_non_null(strstr(err.msg, "k=25"));
    dfm_error_clear(&err);
    prm.k = 10, prm.w_orient = 1.0;  // orientation without meshes
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, fx.fx, fx.fy, fx.p, NULL, NULL, &prm, &err), -1);
    assert_non_null(strstr(err.msg, "meshes"));
    dfm_error_clear(&err);
    prm.w_orient = 0;
    for (int v = 0; v < fx.sx.ops.nv; v++) fx.fx[v * fx.p + 2] = 0.0;  // a zero descriptor
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, fx.fx, fx.fy, fx.p, NULL, NULL, &prm, &err), -1);
    assert_non_null(strstr(err.msg, "descriptor 2"));
    dfm_error_clear(&err);
    prm.w_lap = -1;
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, fx.fy, fx.fy, fx.p, NULL, NULL, &prm, &err), -1);
    assert_non_null(strstr(err.msg, ">= 0"));
    free_fixture(&fx);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_minimiser),
        cmocka_unit_test(test_orientation_mirror),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
