// Heat-method geodesics: accuracy against exact distances (great circles on a ~5k-vertex unit
// sphere, Euclidean on a plane patch), consistency of multi-source blocks, scaling, components,
// errors, and speed for many sources.
//
// Error metric: mean over target vertices of |d − d_exact| / d_exact, excluding the vertices
// within 2h of the source (h the mean edge length): there d_exact is a couple of edge lengths
// and the relative error of any mesh-based distance is dominated by the discretisation of the
// point source. The source itself is exactly 0 and is checked separately.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geom/heat_geodesics.h"
#include "geom/laplacian.h"
#include "geom/shapes.h"

// ---- a geodesic sphere with V = 10 n² + 2 vertices (n = 22: 4842), radius 1 ----
typedef struct Pt {
    double x[3];
    int id;
} Pt;

static int cmp_pt(const void *a, const void *b) {
    const Pt *p = a, *q = b;
    for (int d = 0; d < 3; d++)
        if (p->x[d] != q->x[d]) return p->x[d] < q->x[d] ? -1 : 1;
    return 0;
}

static void geodesic_sphere(Mesh *out, int n) {
    Mesh ico = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&ico, 0, 1.0, &err), 0);
    int per = (n + 1) * (n + 2) / 2, np = 20 * per;
    Pt *pts = malloc(sizeof(Pt) * np);
    for (int f = 0; f < 20; f++) {
        const int *t = ico.faces + 3 * f;
        int order[3] = {0, 1, 2};  // corners in increasing vertex index: identical sums across faces
        for (int a = 0; a < 3; a++)
            for (int b = a + 1; b < 3; b++)
                if (t[order[b]] < t[order[a]]) {
                    int s = order[a];
                    order[a] = order[b];
                    order[b] = s;
                }
        int q = 0;
        for (int i = 0; i <= n; i++)
            for (int j = 0; j <= n - i; j++, q++) {
                int w[3] = {n - i - j, i, j};
                double p[3] = {0, 0, 0};
                for (int c = 0; c < 3; c++) {
                    int corner = order[c];
                    double wt = w[corner] / (double)n;
                    for (int d = 0; d < 3; d++) p[d] += wt * ico.verts[3 * t[corner] + d];
                }
                double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
                Pt *o = pts + f * per + q;
                for (int d = 0; d < 3; d++) o->x[d] = p[d] / l;
                o->id = f * per + q;
            }
    }
    Pt *sorted = malloc(sizeof(Pt) * np);
    memcpy(sorted, pts, sizeof(Pt) * np);
    qsort(sorted, np, sizeof(Pt), cmp_pt);
    int *gid = malloc(sizeof(int) * np);
    int nv = 0;
    out->verts = malloc(sizeof(double) * 3 * np);
    for (int k = 0; k < np; k++) {
        if (k == 0 || cmp_pt(&sorted[k], &sorted[k - 1]) != 0) {
            memcpy(out->verts + 3 * nv, sorted[k].x, sizeof(double) * 3);
            nv++;
        }
        gid[sorted[k].id] = nv - 1;
    }
    assert_int_equal(nv, 10 * n * n + 2);
    out->nv = nv;
    out->nf = 20 * n * n;
    out->faces = malloc(sizeof(int) * 3 * out->nf);
    int nf = 0;
#define LID(i, j) ((i) * (n + 1) - (i) * ((i) - 1) / 2 + (j))
    for (int f = 0; f < 20; f++)
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n - i; j++) {
                int *o = out->faces + 3 * nf++;
                o[0] = gid[f * per + LID(i, j)];
                o[1] = gid[f * per + LID(i + 1, j)];
                o[2] = gid[f * per + LID(i, j + 1)];
                if (i + j < n - 1) {
                    o = out->faces + 3 * nf++;
                    o[0] = gid[f * per + LID(i + 1, j)];
                    o[1] = gid[f * per + LID(i + 1, j + 1)];
                    o[2] = gid[f * per + LID(i, j + 1)];
                }
            }
#undef LID
    assert_int_equal(nf, out->nf);
    free(pts);
    free(sorted);
    free(gid);
    mesh_free(&ico);
}

typedef struct Ops {
    SparseD L;
    double *mass;
    HeatGeodesics *hg;
} Ops;

static void ops_init(Ops *o, const Mesh *m) {
    DfmError err = {0};
    o->mass = malloc(sizeof(double) * m->nv);
    assert_int_equal(geom_cotan_laplacian(m, &o->L, o->mass, &err), 0);
    o->hg = heat_geodesics_init(m, &o->L, o->mass, &err);
    if (!o->hg) fprintf(stderr, "%s\n", err.msg);
    assert_non_null(o->hg);
}

static void ops_free(Ops *o) {
    heat_geodesics_free(o->hg);
    sparse_free(&o->L);
    free(o->mass);
}

static double mean_edge(const Mesh *m) {
    double s = 0;
    for (int f = 0; f < m->nf; f++)
        for (int c = 0; c < 3; c++) {
            const double *a = m->verts + 3 * m->faces[3 * f + c], *b = m->verts + 3 * m->faces[3 * f + (c + 1) % 3];
            s += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
        }
    return s / (3.0 * m->nf);
}

// Mean relative error of dist (n_src, V) against exact(src, v), excluding d_exact < excl.
static double mean_rel_error(const double *dist, const int *src, int ns, int nv, double excl,
                             double (*exact)(const Mesh *, int, int), const Mesh *m, double *max_err) {
    double sum = 0, mx = 0;
    long cnt = 0;
    for (int s = 0; s < ns; s++) {
        assert_true(dist[(size_t)s * nv + src[s]] == 0.0);
        for (int v = 0; v < nv; v++) {
            double de = exact(m, src[s], v);
            if (de < excl) continue;
            double e = fabs(dist[(size_t)s * nv + v] - de) / de;
            sum += e;
            mx = fmax(mx, e);
            cnt++;
        }
    }
    if (max_err) *max_err = mx;
    return sum / cnt;
}

static double great_circle(const Mesh *m, int a, int b) {
    const double *p = m->verts + 3 * a, *q = m->verts + 3 * b;
    double c = p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    // atan2 form: accurate for small and for antipodal angles.
    double cx = p[1] * q[2] - p[2] * q[1], cy = p[2] * q[0] - p[0] * q[2], cz = p[0] * q[1] - p[1] * q[0];
    return atan2(sqrt(cx * cx + cy * cy + cz * cz), c);
}

static double euclid(const Mesh *m, int a, int b) {
    const double *p = m->verts + 3 * a, *q = m->verts + 3 * b;
    return sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
}

static void test_sphere_accuracy(void **state) {
    (void)state;
    Mesh m = {0};
    geodesic_sphere(&m, 22);
    Ops o;
    ops_init(&o, &m);
    double h = mean_edge(&m);
    int src[6] = {0, 17, 999, 2500, 3333, 4841};
    double *dist = malloc(sizeof(double) * 6 * m.nv);
    DfmError err = {0};
    assert_int_equal(heat_geodesics_distances(o.hg, src, 6, dist, &err), 0);
    double mx, e = mean_rel_error(dist, src, 6, m.nv, 2 * h, great_circle, &m, &mx);
    double mx_all, e_all = mean_rel_error(dist, src, 6, m.nv, 1e-12, great_circle, &m, &mx_all);
    print_message("sphere V=%d h=%.4f t=%.3g: mean rel error %.4f%% (max %.2f%%) beyond 2h; %.4f%% over all\n", m.nv,
                  h, heat_geodesics_time(o.hg), 100 * e, 100 * mx, 100 * e_all);
    assert_true(e <= 0.02);
    assert_true(e_all <= 0.05);
    free(dist);
    ops_free(&o);
    mesh_free(&m);
}

static void test_plane_accuracy(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_plane(&m, 70, 70, 0.2, 9, &err), 0);
    Ops o;
    ops_init(&o, &m);
    double h = mean_edge(&m);
    int src[3] = {35 * 70 + 35, 0, 10 * 70 + 50};  // centre, a corner, off-centre
    double *dist = malloc(sizeof(double) * 3 * m.nv);
    assert_int_equal(heat_geodesics_distances(o.hg, src, 3, dist, &err), 0);
    double mx, e = mean_rel_error(dist, src, 3, m.nv, 2 * h, euclid, &m, &mx);
    print_message("plane V=%d: mean rel error %.4f%% (max %.2f%%) beyond 2h\n", m.nv, 100 * e, 100 * mx);
    assert_true(e <= 0.02);
    free(dist);
    ops_free(&o);
    mesh_free(&m);
}

// Blocks: 300 sources in one call (crossing block boundaries, with repeats) equal single calls;
// scaling the mesh scales the distances.
static void test_blocks_and_scale(void **state) {
    (void)state;
    Mesh m = {0}, m2 = {0};
    DfmError err = {0};
    assert_int_equal(shapes_torus(&m, 72, 30, 1.0, 0.4, &err), 0);
    Ops o;
    ops_init(&o, &m);
    enum { NS = 300 };
    int src[NS];
    for (int s = 0; s < NS; s++) src[s] = (s * 37) % m.nv;
    src[299] = src[0];
    double *all = malloc(sizeof(double) * NS * m.nv), *one = malloc(sizeof(double) * m.nv);
    assert_int_equal(heat_geodesics_distances(o.hg, src, NS, all, &err), 0);
    for (int s = 0; s < NS; s += 29) {
        assert_int_equal(heat_geodesics_distances(o.hg, src + s, 1, one, &err), 0);
        for (int v = 0; v < m.nv; v++) assert_true(fabs(one[v] - all[(size_t)s * m.nv + v]) <= 1e-12 * (1 + one[v]));
    }
    for (int v = 0; v < m.nv; v++) assert_true(all[(size_t)299 * m.nv + v] == all[v]);
    // Symmetry d(a, b) ≈ d(b, a) (the heat method is not exactly symmetric): relative gap.
    double asym = 0, asym_mean = 0;
    // Pairs of sources several edge lengths apart (relative errors within a few h of the
    // source are large for any mesh distance).
    for (int s = 0; s < 50; s++) {
        int a = src[s], b = src[s + 100];
        double dab = all[(size_t)s * m.nv + b], dba = all[(size_t)(s + 100) * m.nv + a];
        double r = fabs(dab - dba) / fmax(dab, dba);
        asym = fmax(asym, r);
        asym_mean += r / 50;
    }
    print_message("torus V=%d: relative asymmetry mean %.3g max %.3g\n", m.nv, asym_mean, asym);
    assert_true(asym_mean < 0.03 && asym < 0.1);
    // Scale ×3 (and move): distances ×3.
    assert_int_equal(mesh_copy(&m2, &m), 0);
    double R[9], t[3] = {4, 5, 6};
    shapes_rotation(R, 0, 1, 1, 2.0);
    shapes_transform(&m2, R, t, 3.0);
    Ops o2;
    ops_init(&o2, &m2);
    assert_int_equal(heat_geodesics_distances(o2.hg, src, 1, one, &err), 0);
    for (int v = 0; v < m.nv; v++) assert_true(fabs(one[v] - 3 * all[v]) <= 1e-8 * (1 + one[v]));
    free(all);
    free(one);
    ops_free(&o);
    ops_free(&o2);
    mesh_free(&m);
    mesh_free(&m2);
}

// Two components: distances into the other one are +INFINITY, and each component's own
// distances match those computed on it alone.
static void test_components(void **state) {
    (void)state;
    Mesh a = {0}, both = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&a, 3, 1.0, &err), 0);
    both.nv = 2 * a.nv;
    both.nf = 2 * a.nf;
    both.verts = malloc(sizeof(double) * 3 * both.nv);
    both.faces = malloc(sizeof(int) * 3 * both.nf);
    for (int i = 0; i < 3 * a.nv; i++) {
        both.verts[i] = a.verts[i];
        both.verts[3 * a.nv + i] = a.verts[i] + (i % 3 == 0 ? 5.0 : 0.0);
    }
    for (int i = 0; i < 3 * a.nf; i++) {
        both.faces[i] = a.faces[i];
        both.faces[3 * a.nf + i] = a.faces[i] + a.nv;
    }
    Ops oa, ob;
    ops_init(&oa, &a);
    ops_init(&ob, &both);
    int s1 = 5, s2[2] = {5, a.nv + 5};
    double *d1 = malloc(sizeof(double) * a.nv), *d2 = malloc(sizeof(double) * 2 * both.nv);
    assert_int_equal(heat_geodesics_distances(oa.hg, &s1, 1, d1, &err), 0);
    assert_int_equal(heat_geodesics_distances(ob.hg, s2, 2, d2, &err), 0);
    for (int v = 0; v < a.nv; v++) {
        assert_true(fabs(d2[v] - d1[v]) < 1e-9);
        assert_true(isinf(d2[a.nv + v]));
        assert_true(isinf(d2[both.nv + v]));
        assert_true(fabs(d2[both.nv + a.nv + v] - d1[v]) < 1e-9);
    }
    free(d1);
    free(d2);
    ops_free(&oa);
    ops_free(&ob);
    mesh_free(&a);
    mesh_free(&both);
}

static void test_errors(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&m, 1, 1.0, &err), 0);
    Ops o;
    ops_init(&o, &m);
    int bad = m.nv;
    double *d = malloc(sizeof(double) * m.nv);
    assert_int_equal(heat_geodesics_distances(o.hg, &bad, 1, d, &err), -1);
    assert_non_null(strstr(err.msg, "outside"));
    dfm_error_clear(&err);
    o.mass[3] = 0;
    assert_null(heat_geodesics_init(&m, &o.L, o.mass, &err));
    assert_non_null(strstr(err.msg, "vertex 3"));
    dfm_error_clear(&err);
    SparseD small = o.L;
    small.rows = small.cols = 5;
    assert_null(heat_geodesics_init(&m, &small, o.mass, &err));
    assert_non_null(strstr(err.msg, "L is 5 x 5"));
    free(d);
    ops_free(&o);
    mesh_free(&m);
}

// Many sources in one call (the evaluation workload: every ground-truth point) on the 5k
// sphere: 200 sources spread over the vertices, in several blocks of right-hand sides, as
// accurate as a few. (The all-sources workload is timed by bench/run heat_geodesics --sphere.)
static void test_many_sources(void **state) {
    (void)state;
    Mesh m = {0};
    geodesic_sphere(&m, 22);
    Ops o;
    ops_init(&o, &m);
    enum { NS = 200 };
    int src[NS];
    for (int s = 0; s < NS; s++) src[s] = (int)(((long)s * m.nv) / NS);
    double *dist = malloc(sizeof(double) * (size_t)NS * m.nv);
    DfmError err = {0};
    assert_int_equal(heat_geodesics_distances(o.hg, src, NS, dist, &err), 0);
    double e = mean_rel_error(dist, src, NS, m.nv, 2 * mean_edge(&m), great_circle, &m, NULL);
    print_message("%d sources on the sphere (V = %d): mean rel error %.4f%%\n", NS, m.nv, 100 * e);
    assert_true(e <= 0.02);
    for (int s = 0; s < NS; s++) assert_true(dist[(size_t)s * m.nv + src[s]] == 0.0);
    free(dist);
    ops_free(&o);
    mesh_free(&m);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_accuracy),    cmocka_unit_test(test_plane_accuracy),
        cmocka_unit_test(test_blocks_and_scale),   cmocka_unit_test(test_components),
        cmocka_unit_test(test_errors),             cmocka_unit_test(test_many_sources),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
