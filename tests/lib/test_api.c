// libdfm's public API (include/dfm/*.h), linked against libdfm.so like a user's program, on a
// generated bumpy torus (no data needed): meshes from arrays and their errors, the Laplacian's
// structure (symmetric, zero row sums, mass = area), the eigenbasis (ascending, M-orthonormal,
// L phi = lambda M phi with the API's own L), HKS against its formula, WKS's unit integrals,
// point maps <-> functional maps and ZoomOut on the identity, matching (axiomatic and with
// the shipped model: valid, deterministic, cache = no cache), the geodesic error of the
// identity, OFF round trip, and errors reported through DfmError, never a crash.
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

#include "dfm/dfm.h"
#include "test_util.h"

// A closed torus of n x m vertices with a smooth radial bump (no multiple eigenvalues).
// Outputs: *verts (n m, 3), *faces (2 n m, 3), malloc'd.
static void bumpy_torus(int n, int m, double **verts, int **faces) {
    double *v = malloc(sizeof(double) * 3 * (size_t)n * m);
    int *f = malloc(sizeof(int) * 6 * (size_t)n * m);
    assert_non_null(v);
    assert_non_null(f);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++) {
            double u = 2 * M_PI * i / n, w = 2 * M_PI * j / m;
            double r = 0.4 * (1 + 0.1 * cos(u) * sin(2 * w) + 0.05 * sin(3 * u + w)), R = 1 + 0.2 * cos(u + 0.3);
            double *p = v + 3 * ((size_t)i * m + j);
            p[0] = (R + r * cos(w)) * cos(u), p[1] = (R + r * cos(w)) * sin(u), p[2] = r * sin(w);
            int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
            int *q = f + 6 * ((size_t)i * m + j);
            q[0] = a, q[1] = b, q[2] = c, q[3] = a, q[4] = c, q[5] = d;
        }
    *verts = v;
    *faces = f;
}

static DfmMesh *torus_mesh(int n, int m) {
    double *v;
    int *f;
    bumpy_torus(n, m, &v, &f);
    DfmError err = {0};
    DfmMesh *mesh = dfm_mesh_from_arrays(v, n * m, f, 2 * n * m, &err);
    assert_false(err.failed);
    assert_non_null(mesh);
    free(v), free(f);
    return mesh;
}

static void test_mesh_arrays_and_errors(void **state) {
    (void)state;
    double *v;
    int *f;
    bumpy_torus(12, 8, &v, &f);
    DfmError err = {0};
    DfmMesh *mesh = dfm_mesh_from_arrays(v, 96, f, 192, &err);
    assert_non_null(mesh);
    assert_int_equal(dfm_mesh_num_vertices(mesh), 96);
    assert_int_equal(dfm_mesh_num_faces(mesh), 192);
    double *v2 = malloc(sizeof(double) * 3 * 96);
    int *f2 = malloc(sizeof(int) * 3 * 192);
    dfm_mesh_vertices(v2, mesh);
    dfm_mesh_faces(f2, mesh);
    assert_memory_equal(v, v2, sizeof(double) * 3 * 96);
    assert_memory_equal(f, f2, sizeof(int) * 3 * 192);
    assert_int_equal(dfm_mesh_normalize(mesh, &err), 0);
    assert_true(fabs(dfm_mesh_area(mesh) - 1) < 1e-12);
    // OFF round trip: the same doubles.
    char path[] = "/tmp/dfm_test_api_XXXXXX.off";
    int fd = mkstemps(path, 4);
    assert_true(fd >= 0);
    close(fd);
    assert_int_equal(dfm_mesh_write_off(path, mesh, &err), 0);
    DfmMesh *back = dfm_mesh_read(path, &err);
    assert_non_null(back);
    double *v3 = malloc(sizeof(double) * 3 * 96);
    dfm_mesh_vertices(v2, mesh);
    dfm_mesh_vertices(v3, back);
    assert_memory_equal(v2, v3, sizeof(double) * 3 * 96);
    unlink(path);
    // Errors: an index out of range names the face; NULL arrays; a missing file; the NULL handle.
    f[7] = 500;
    DfmError e1 = {0};
    assert_null(dfm_mesh_from_arrays(v, 96, f, 192, &e1));
    assert_true(e1.failed);
    assert_non_null(strstr(e1.msg, "500"));
    DfmError e2 = {0};
    assert_null(dfm_mesh_from_arrays(NULL, 96, f, 192, &e2));
    assert_non_null(strstr(e2.msg, "dfm_mesh_from_arrays"));
    DfmError e3 = {0};
    assert_null(dfm_mesh_read("/nonexistent/x.off", &e3));
    assert_non_null(strstr(e3.msg, "/nonexistent/x.off"));
    assert_null(dfm_mesh_read("/nonexistent/x.off", NULL));  // err may be NULL
    assert_int_equal(dfm_mesh_num_vertices(NULL), 0);
    DfmError e4 = {0};
    assert_int_equal(dfm_mesh_normalize(NULL, &e4), -1);
    assert_true(e4.failed);
    dfm_mesh_free(NULL);
    dfm_mesh_free(back);
    dfm_mesh_free(mesh);
    free(v), free(f), free(v2), free(f2), free(v3);
}

static void test_laplacian_eigenbasis_descriptors(void **state) {
    (void)state;
    DfmMesh *mesh = torus_mesh(40, 25);  // 1000 vertices: the sparse (ARPACK) eigensolver
    DfmError err = {0};
    assert_int_equal(dfm_mesh_normalize(mesh, &err), 0);
    const int nv = 1000, k = 20;
    int nnz = dfm_laplacian_nnz(mesh, &err);
    assert_int_equal(nnz, nv + 2 * 3 * nv);  // the diagonal and both triangles of 3 V edges
    int *rp = malloc(sizeof(int) * (nv + 1)), *ci = malloc(sizeof(int) * nnz);
    double *val = malloc(sizeof(double) * nnz), *mass = malloc(sizeof(double) * nv);
    assert_int_equal(dfm_laplacian(rp, ci, val, mass, mesh, &err), 0);
    double msum = 0;
    for (int i = 0; i < nv; i++) {
        double rs = 0;
        for (int p = rp[i]; p < rp[i + 1]; p++) {
            rs += val[p];
            int j = ci[p], q = rp[j];
            while (q < rp[j + 1] && ci[q] != i) q++;
            assert_true(q < rp[j + 1] && val[q] == val[p]);  // exactly symmetric
        }
        assert_true(fabs(rs) < 1e-10);
        msum += mass[i];
    }
    assert_true(fabs(msum - 1) < 1e-12);
    double *evals = malloc(sizeof(double) * k), *evecs = malloc(sizeof(double) * nv * k);
    double *mass2 = malloc(sizeof(double) * nv);
    assert_int_equal(dfm_eigenbasis(evals, evecs, mass2, mesh, k, &err), 0);
    assert_memory_equal(mass, mass2, sizeof(double) * nv);
    assert_true(fabs(evals[0]) < 1e-9);
    for (int a = 0; a < k; a++) {
        if (a) assert_true(evals[a] > evals[a - 1]);
        for (int b = 0; b < k; b++) {
            double g = 0;
            for (int i = 0; i < nv; i++) g += evecs[i * k + a] * mass[i] * evecs[i * k + b];
            assert_true(fabs(g - (a == b)) < 1e-9);
        }
        double res = 0, nrm = 0;  // || L phi - lambda M phi || relative to || lambda M phi ||
        for (int i = 0; i < nv; i++) {
            double lp = 0;
            for (int p = rp[i]; p < rp[i + 1]; p++) lp += val[p] * evecs[ci[p] * k + a];
            double r = lp - evals[a] * mass[i] * evecs[i * k + a];
            res += r * r;
            nrm += pow(evals[a] * mass[i] * evecs[i * k + a], 2);
        }
        if (a) assert_true(sqrt(res) < 1e-7 * sqrt(nrm));
    }
    double *hks = malloc(sizeof(double) * nv * 4), times[4] = {0.01, 0.05, 0.2, 1};
    assert_int_equal(dfm_hks(hks, evals, evecs, nv, k, times, 4, &err), 0);
    for (int i = 0; i < nv; i += 97)
        for (int t = 0; t < 4; t++) {
            double ref = 0;
            for (int a = 0; a < k; a++) ref += exp(-evals[a] * times[t]) * evecs[i * k + a] * evecs[i * k + a];
            assert_true(fabs(hks[i * 4 + t] - ref) < 1e-12 * ref);
        }
    double *wks = malloc(sizeof(double) * nv * 10);
    assert_int_equal(dfm_wks(wks, evals, evecs, nv, k, 10, &err), 0);
    for (int e = 0; e < 10; e++) {
        double s = 0;
        for (int i = 0; i < nv; i++) s += mass[i] * wks[i * 10 + e];
        assert_true(fabs(s - 1) < 1e-9);
    }
    // Errors: k out of range; negative HKS time.
    DfmError e1 = {0};
    assert_int_equal(dfm_eigenbasis(evals, evecs, NULL, mesh, nv, &e1), -1);
    assert_non_null(strstr(e1.msg, "1 <= k < V"));
    DfmError e2 = {0};
    times[1] = -1;
    assert_int_equal(dfm_hks(hks, evals, evecs, nv, k, times, 4, &e2), -1);
    assert_true(e2.failed);
    // Point maps and functional maps: the identity both ways, ZoomOut keeps it.
    int *map = malloc(sizeof(int) * nv);
    for (int i = 0; i < nv; i++) map[i] = i;
    double *c = malloc(sizeof(double) * k * k);
    assert_int_equal(dfm_fmap_from_pointmap(c, map, k, k, evecs, mass, nv, k, evecs, nv, k, &err), 0);
    for (int a = 0; a < k; a++)
        for (int b = 0; b < k; b++) assert_true(fabs(c[a * k + b] - (a == b)) < 1e-9);
    memset(map, 0, sizeof(int) * nv);
    assert_int_equal(dfm_pointmap_from_fmap(map, c, k, k, evecs, nv, k, evecs, nv, k, &err), 0);
    for (int i = 0; i < nv; i++) assert_int_equal(map[i], i);
    double *c1 = malloc(sizeof(double) * k * k), *c0 = malloc(sizeof(double) * 100);
    for (int a = 0; a < 10; a++)
        for (int b = 0; b < 10; b++) c0[a * 10 + b] = c[a * k + b];
    assert_int_equal(dfm_zoomout(c1, map, c0, 10, k, 2, evecs, mass, nv, k, evecs, nv, k, &err), 0);
    for (int i = 0; i < nv; i++) assert_int_equal(map[i], i);
    DfmError e3 = {0};
    assert_int_equal(dfm_pointmap_from_fmap(map, c, k + 1, k, evecs, nv, k, evecs, nv, k, &e3), -1);
    assert_non_null(strstr(e3.msg, "k <= ld"));
    // The geodesic error of the identity is 0.
    int gt[5] = {0, 10, 200, 500, 999};
    double mean = -1, errs[5];
    assert_int_equal(dfm_geodesic_error(&mean, errs, map, nv, mesh, gt, gt, 5, &err), 0);
    assert_true(mean == 0 && errs[3] == 0);
    map[10] = 20;  // one point off: a positive error at that point only
    assert_int_equal(dfm_geodesic_error(&mean, errs, map, nv, mesh, gt, gt, 5, &err), 0);
    assert_true(mean > 0 && errs[1] > 0 && errs[0] == 0);
    map[3] = nv;
    DfmError e4 = {0};
    assert_int_equal(dfm_geodesic_error(&mean, errs, map, nv, mesh, gt, gt, 5, &e4), -1);
    assert_non_null(strstr(e4.msg, "map[3]"));
    assert_false(err.failed);
    free(rp), free(ci), free(val), free(mass), free(mass2), free(evals), free(evecs), free(hks), free(wks);
    free(map), free(c), free(c1), free(c0);
    dfm_mesh_free(mesh);
}

static void test_match(void **state) {
    (void)state;
    DfmMesh *a = torus_mesh(40, 25), *b = torus_mesh(42, 24);
    const int nv = 1000;
    int *m1 = malloc(sizeof(int) * nv), *m2 = malloc(sizeof(int) * nv), *m3 = malloc(sizeof(int) * nv);
    DfmError err = {0};
    assert_int_equal(dfm_match(m1, a, b, NULL, -1, -1, 0, &err), 0);
    for (int i = 0; i < nv; i++) assert_true(m1[i] >= 0 && m1[i] < 42 * 24);
    assert_int_equal(dfm_match(m2, a, b, NULL, -1, -1, DFM_NO_CACHE, &err), 0);  // cached = not cached
    assert_memory_equal(m1, m2, sizeof(int) * nv);
    assert_int_equal(dfm_match(m3, a, b, NULL, 30, 40, 0, &err), 0);  // with ZoomOut
    for (int i = 0; i < nv; i++) assert_true(m3[i] >= 0 && m3[i] < 42 * 24);
    // The shipped model: valid, and the same map twice.
    char path[4096];
    snprintf(path, sizeof path, "%s/checkpoints/faust_r_unsupervised.safetensors", test_source_dir());
    DfmModel *model = dfm_model_open(path, &err);
    assert_non_null(model);
    assert_int_equal(dfm_model_num_eigenpairs(model), 128);
    const int p = dfm_model_num_features(model);
    assert_true(p > 0);
    float *feat = malloc(sizeof(float) * nv * p), *feat2 = malloc(sizeof(float) * nv * p);
    assert_int_equal(dfm_model_features(feat, model, a, 0, &err), 0);
    assert_int_equal(dfm_model_features(feat2, model, a, DFM_NO_CACHE, &err), 0);
    assert_memory_equal(feat, feat2, sizeof(float) * nv * p);
    for (int i = 0; i < nv * p; i++) assert_true(isfinite(feat[i]));
    assert_int_equal(dfm_match(m1, a, b, model, -1, -1, 0, &err), 0);
    assert_int_equal(dfm_match(m2, a, b, model, 0, 0, 0, &err), 0);
    for (int i = 0; i < nv; i++) assert_true(m1[i] >= 0 && m1[i] < 42 * 24 && m2[i] >= 0 && m2[i] < 42 * 24);
    assert_int_equal(dfm_match(m3, a, b, model, -1, -1, 0, &err), 0);
    assert_memory_equal(m1, m3, sizeof(int) * nv);
    assert_false(err.failed);
    // Errors: a bad ZoomOut range, beyond the model's eigenpairs, a mesh below them, a junk checkpoint.
    DfmError e1 = {0};
    assert_int_equal(dfm_match(m1, a, b, NULL, 40, 30, 0, &e1), -1);
    assert_non_null(strstr(e1.msg, "zoomout"));
    assert_non_null(strstr(e1.msg, "2 <= K0 <= K1 <= 1024"));  // the CLI's rule (fmap/zoomout_range.h)
    DfmError e0 = {0};
    assert_int_equal(dfm_match(m1, a, b, NULL, 1, 30, 0, &e0), -1);
    assert_true(e0.failed);
    DfmError e2 = {0};
    assert_int_equal(dfm_match(m1, a, b, model, 30, 200, 0, &e2), -1);
    assert_true(e2.failed);
    DfmMesh *small = torus_mesh(10, 8);
    DfmError e3 = {0};
    assert_int_equal(dfm_match(m1, small, small, model, -1, -1, 0, &e3), -1);
    assert_non_null(strstr(e3.msg, "vertices"));
    DfmError e4 = {0};
    snprintf(path, sizeof path, "%s/README.md", test_source_dir());
    assert_null(dfm_model_open(path, &e4));
    assert_non_null(strstr(e4.msg, "README.md"));
    DfmError e5 = {0};
    assert_int_equal(dfm_match(NULL, a, b, NULL, -1, -1, 0, &e5), -1);
    dfm_model_free(model);
    dfm_model_free(NULL);
    dfm_mesh_free(small);
    dfm_mesh_free(a), dfm_mesh_free(b);
    free(m1), free(m2), free(m3), free(feat), free(feat2);
}

int main(void) {
    // A private operator cache (never the user's).
    char cache[] = "/tmp/dfm_test_api_cache_XXXXXX";
    if (!mkdtemp(cache)) return 1;
    setenv("DFM_CACHE", cache, 1);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mesh_arrays_and_errors),
        cmocka_unit_test(test_laplacian_eigenbasis_descriptors),
        cmocka_unit_test(test_match),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", cache);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", cache);
    return rc;
}
