// Geodesic-error evaluation: zero for an exact map, the ~0.39 floor of the FAUST_r
// ground-truth vertex map (../shared/data/README.md), PCK monotone, CSV well-formed and
// atomic, summaries, and bad input.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/rng.h"
#include "fmap/eval.h"
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/shapes.h"
#include "geom/vts_io.h"
#include "test_util.h"

static const char *g_data;

static void test_exact_map_scores_zero(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&m, 3, 1.0, &err), 0);
    int *ids = malloc(sizeof(int) * m.nv), *id_map = malloc(sizeof(int) * m.nv), *off = malloc(sizeof(int) * m.nv);
    for (int v = 0; v < m.nv; v++) ids[v] = v, id_map[v] = v, off[v] = (v + 1) % m.nv;
    FmapGeoTable tab;
    assert_int_equal(fmap_geo_table_build(&tab, &m, ids, m.nv, &err), 0);
    double *e = malloc(sizeof(double) * m.nv), mean;
    assert_int_equal(fmap_eval_pair(e, &mean, id_map, m.nv, ids, ids, m.nv, &tab, &err), 0);
    assert_true(mean == 0.0);
    for (int v = 0; v < m.nv; v++) assert_true(e[v] == 0.0);
    // A map shifted by one vertex id is wrong almost everywhere: error clearly > 0, and the
    // errors are divided by sqrt(area) (the sphere has area ≈ 4π: distances ≤ π / sqrt(4π)).
    assert_int_equal(fmap_eval_pair(e, &mean, off, m.nv, ids, ids, m.nv, &tab, &err), 0);
    assert_true(mean > 1.0);
    for (int v = 0; v < m.nv; v++) assert_true(e[v] <= 1.05 * M_PI / sqrt(4 * M_PI));
    // Bad input: a target vertex that is not a source of the table, a map out of range.
    int one_src = 0;
    FmapGeoTable small;
    assert_int_equal(fmap_geo_table_build(&small, &m, &one_src, 1, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &mean, id_map, m.nv, ids, ids, 2, &small, &err), -1);
    assert_non_null(strstr(err.msg, "not a source of the geodesic table"));
    dfm_error_clear(&err);
    off[0] = m.nv;
    assert_int_equal(fmap_eval_pair(NULL, &mean, off, m.nv, ids, ids, 1, &tab, &err), -1);
    assert_non_null(strstr(err.msg, "outside"));
    dfm_error_clear(&err);
    fmap_geo_table_free(&small);
    ids[0] = -1;
    assert_int_equal(fmap_geo_table_build(&small, &m, ids, 1, &err), -1);
    assert_non_null(strstr(err.msg, "vertex -1"));
    fmap_geo_table_free(&tab);
    free(ids), free(id_map), free(off), free(e);
    mesh_free(&m);
}

// The best vertex map is the minimum over all maps: on a small source (3 vertices, 9 points
// that share them) onto an icosphere (42 vertices), every one of the 42^3 vertex maps is scored
// and none is lower; the ground-truth vertex map is not lower either. Bad input is refused.
static void test_best_vertex_map_is_optimal(void **state) {
    (void)state;
    Mesh m = {0};
    DfmError err = {0};
    assert_int_equal(shapes_icosphere(&m, 1, 1.0, &err), 0);
    assert_int_equal(m.nv, 42);
    enum { NX = 3, N = 9 };
    Rng rng;
    rng_seed(&rng, 7);
    int gx[N], gy[N];
    for (int i = 0; i < N; i++) gx[i] = i % NX, gy[i] = (int)rng_below(&rng, (uint64_t)m.nv);
    FmapGeoTable tab;
    assert_int_equal(fmap_geo_table_build(&tab, &m, gy, N, &err), 0);
    int best[NX], q[NX];
    double e_best, e, e_min = INFINITY;
    assert_int_equal(fmap_best_vertex_map(best, NX, gx, gy, N, &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e_best, best, NX, gx, gy, N, &tab, &err), 0);
    for (q[0] = 0; q[0] < m.nv; q[0]++)
        for (q[1] = 0; q[1] < m.nv; q[1]++)
            for (q[2] = 0; q[2] < m.nv; q[2]++) {
                assert_int_equal(fmap_eval_pair(NULL, &e, q, NX, gx, gy, N, &tab, &err), 0);
                if (e < e_min) e_min = e;
            }
    fprintf(stderr, "best vertex map %.6f, brute-force minimum over 42^3 maps %.6f\n", e_best, e_min);
    assert_true(e_best > 0);  // three partners per vertex on a sphere: no map is exact
    assert_true(fabs(e_best - e_min) <= 1e-9 * e_min);
    int gtmap[NX];
    assert_int_equal(fmap_gt_pointmap(gtmap, NX, gx, gy, N, m.nv, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e, gtmap, NX, gx, gy, N, &tab, &err), 0);
    assert_true(e >= e_best);
    // A source vertex whose points all have one partner keeps it; one without points gets gy[0].
    int gx2[3] = {0, 0, 1}, gy2[3] = {gy[4], gy[4], gy[5]}, b2[NX];
    assert_int_equal(fmap_best_vertex_map(b2, NX, gx2, gy2, 3, &tab, &err), 0);
    assert_int_equal(b2[0], gy[4]);
    assert_int_equal(b2[1], gy[5]);
    assert_int_equal(b2[2], gy2[0]);
    // Bad input: a source vertex out of range, a partner that is not a row of the table.
    gx2[1] = NX;
    assert_int_equal(fmap_best_vertex_map(b2, NX, gx2, gy2, 3, &tab, &err), -1);
    assert_non_null(strstr(err.msg, "outside"));
    dfm_error_clear(&err);
    gx2[1] = 0;
    int other = 0;
    while (tab.row_of[other] >= 0) other++;
    gy2[2] = other;
    assert_int_equal(fmap_best_vertex_map(b2, NX, gx2, gy2, 3, &tab, &err), -1);
    assert_non_null(strstr(err.msg, "not a source of the geodesic table"));
    dfm_error_clear(&err);
    fmap_geo_table_free(&tab);
    mesh_free(&m);
}

// The ground-truth vertex map of FAUST_r pairs scores about 0.39 (several template points
// share a vertex, so a vertex map cannot honour all of them). Pairs (i, j) among 080–083.
static void test_faust_ground_truth_floor(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    enum { NS = 4 };
    Mesh m[NS];
    int *g[NS], n[NS];
    for (int s = 0; s < NS; s++) {
        snprintf(p, sizeof p, "%s/FAUST_r/off/tr_reg_%03d.off", g_data, 80 + s);
        assert_int_equal(mesh_read(p, &m[s], &err), 0);
        assert_int_equal(mesh_normalize(&m[s], NULL, &err), 0);
        snprintf(p, sizeof p, "%s/FAUST_r/corres/tr_reg_%03d.vts", g_data, 80 + s);
        assert_int_equal(vts_read(p, m[s].nv, &g[s], &n[s], &err), 0);
        assert_int_equal(n[s], 5000);
    }
    double sum = 0;
    int np = 0;
    for (int j = 1; j < NS; j++) {
        FmapGeoTable tab;
        assert_int_equal(fmap_geo_table_build(&tab, &m[j], g[j], n[j], &err), 0);
        for (int i = 0; i < j; i++) {
            int *gt = malloc(sizeof(int) * m[i].nv);
            assert_int_equal(fmap_gt_pointmap(gt, m[i].nv, g[i], g[j], n[i], m[j].nv, &err), 0);
            double e;
            assert_int_equal(fmap_eval_pair(NULL, &e, gt, m[i].nv, g[i], g[j], n[i], &tab, &err), 0);
            double eb;  // the best vertex map: no vertex map scores lower (README: 0.350 on the test pairs)
            assert_int_equal(fmap_best_vertex_map(gt, m[i].nv, g[i], g[j], n[i], &tab, &err), 0);
            assert_int_equal(fmap_eval_pair(NULL, &eb, gt, m[i].nv, g[i], g[j], n[i], &tab, &err), 0);
            fprintf(stderr, "ground-truth vertex map %03d -> %03d: %.3f (x100), best vertex map %.3f\n", 80 + i,
                    80 + j, e, eb);
            assert_true(e > 0.25 && e < 0.55);
            assert_true(eb <= e && eb > 0.2);
            sum += e, np++;
            free(gt);
        }
        fmap_geo_table_free(&tab);
    }
    fprintf(stderr, "mean over %d pairs: %.3f (README: about 0.39)\n", np, sum / np);
    assert_true(fabs(sum / np - 0.39) < 0.06);
    for (int s = 0; s < NS; s++) mesh_free(&m[s]), free(g[s]);
}

// The symmetric ground truth (corres/*.sym.vts): the mirrored ground-truth map scores at the
// floor against it and far off against the ground truth, and the other way round for the
// true map, which is how dfm eval tells a left-right flip from an inaccurate map.
static void test_faust_mirrored_map(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    Mesh m[2];
    int *g[2], *sy[2], n[2], ns[2];
    for (int s = 0; s < 2; s++) {
        snprintf(p, sizeof p, "%s/FAUST_r/off/tr_reg_%03d.off", g_data, 85 + 7 * s);
        assert_int_equal(mesh_read(p, &m[s], &err), 0);
        assert_int_equal(mesh_normalize(&m[s], NULL, &err), 0);
        snprintf(p, sizeof p, "%s/FAUST_r/corres/tr_reg_%03d.vts", g_data, 85 + 7 * s);
        assert_int_equal(vts_read(p, m[s].nv, &g[s], &n[s], &err), 0);
        snprintf(p, sizeof p, "%s/FAUST_r/corres/tr_reg_%03d.sym.vts", g_data, 85 + 7 * s);
        assert_int_equal(vts_read(p, m[s].nv, &sy[s], &ns[s], &err), 0);
        assert_int_equal(ns[s], n[s]);
    }
    int *both = malloc(sizeof(int) * 2 * n[1]);  // table sources: gt and sym vertices of the target
    memcpy(both, g[1], sizeof(int) * n[1]);
    memcpy(both + n[1], sy[1], sizeof(int) * n[1]);
    FmapGeoTable tab;
    assert_int_equal(fmap_geo_table_build(&tab, &m[1], both, 2 * n[1], &err), 0);
    int *gt = malloc(sizeof(int) * m[0].nv), *mir = malloc(sizeof(int) * m[0].nv);
    assert_int_equal(fmap_gt_pointmap(gt, m[0].nv, g[0], g[1], n[0], m[1].nv, &err), 0);
    assert_int_equal(fmap_gt_pointmap(mir, m[0].nv, g[0], sy[1], n[0], m[1].nv, &err), 0);
    double e_gt, e_gt_sym, e_mir, e_mir_sym;
    assert_int_equal(fmap_eval_pair(NULL, &e_gt, gt, m[0].nv, g[0], g[1], n[0], &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e_gt_sym, gt, m[0].nv, g[0], sy[1], n[0], &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e_mir, mir, m[0].nv, g[0], g[1], n[0], &tab, &err), 0);
    assert_int_equal(fmap_eval_pair(NULL, &e_mir_sym, mir, m[0].nv, g[0], sy[1], n[0], &tab, &err), 0);
    fprintf(stderr, "085 -> 092: true map %.3f (vs mirrored gt %.2f); mirrored map %.2f (vs mirrored gt %.3f)\n",
            e_gt, e_gt_sym, e_mir, e_mir_sym);
    assert_true(e_gt < 0.6 && e_mir_sym < 0.6);
    assert_true(e_gt_sym > 20 && e_mir > 20);
    free(gt), free(mir), free(both);
    fmap_geo_table_free(&tab);
    for (int s = 0; s < 2; s++) mesh_free(&m[s]), free(g[s]), free(sy[s]);
}

static void test_pck_monotone(void **state) {
    (void)state;
    enum { N = 20000, NT = 51 };
    double *e = malloc(sizeof(double) * N);
    Rng rng;
    rng_seed(&rng, 11);
    for (int i = 0; i < N; i++) e[i] = (i % 10 == 0) ? 0.0 : 0.1 * fabs(rng_normal(&rng));
    double thr[NT], pck[NT];
    fmap_pck_thresholds(thr, NT, 0.25);
    assert_true(thr[0] == 0.0 && fabs(thr[NT - 1] - 0.25) < 1e-15);
    fmap_pck(pck, e, N, thr, NT);
    for (int t = 1; t < NT; t++) assert_true(pck[t] >= pck[t - 1]);
    assert_true(fabs(pck[0] - 0.1) < 1e-12);  // exactly the zeros
    // Against a direct count.
    for (int t = 0; t < NT; t += 7) {
        long c = 0;
        for (int i = 0; i < N; i++) c += e[i] <= thr[t];
        assert_true(fabs(pck[t] - (double)c / N) < 1e-15);
    }
    double big = 1e9, one;
    fmap_pck(&one, e, N, &big, 1);
    assert_true(one == 1.0);
    free(e);
}

static void test_csv_and_summary(void **state) {
    (void)state;
    FmapPairResult r[4] = {{"a", "b", 1.0, 0.5, false, 0},
                           {"a", "c", 4.0, 0.25, false, 0},
                           {"b", "c", 2.0, 0.75, false, 0},
                           {"c", "d", 10.0, 0.5, false, 0}};
    FmapEvalSummary s;
    fmap_eval_summarize(&s, r, 4);
    assert_int_equal(s.n_sym, 0);
    assert_true(isnan(s.sym_aware_mean_x100));
    assert_true(s.n_pairs == 4 && fabs(s.mean_x100 - 4.25) < 1e-12 && fabs(s.median_x100 - 3.0) < 1e-12);
    assert_true(s.min_x100 == 1.0 && s.max_x100 == 10.0 && fabs(s.mean_seconds - 0.5) < 1e-12);
    fmap_eval_summarize(&s, r, 3);
    assert_true(fabs(s.median_x100 - 2.0) < 1e-12);

    char dir[] = "/tmp/dfm_test_eval_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[512], line[256];
    snprintf(path, sizeof path, "%s/pairs.csv", dir);
    DfmError err = {0};
    assert_int_equal(fmap_eval_write_pairs_csv(path, r, 4, &err), 0);
    // Renamed into place: the directory holds pairs.csv only, no temporary file.
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n_entries = 0;
    for (struct dirent *de; (de = readdir(d));)
        if (strcmp(de->d_name, ".") && strcmp(de->d_name, "..")) {
            assert_string_equal(de->d_name, "pairs.csv");
            n_entries++;
        }
    closedir(d);
    assert_int_equal(n_entries, 1);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "source,target,error_x100,seconds\n");
    int rows = 0;
    char a[64], b[64];
    double e, sec;
    while (fgets(line, sizeof line, f)) {
        assert_int_equal(sscanf(line, "%63[^,],%63[^,],%lf,%lf", a, b, &e, &sec), 4);
        assert_string_equal(a, r[rows].src);
        assert_true(fabs(e - r[rows].err_x100) < 1e-6 && fabs(sec - r[rows].seconds) < 1e-6);
        rows++;
    }
    fclose(f);
    assert_int_equal(rows, 4);
    remove(path);

    // With the symmetric ground truth on three pairs, one of them flipped (10 against 1.5).
    r[0].has_sym = r[1].has_sym = r[3].has_sym = true;
    r[0].sym_x100 = 40, r[1].sym_x100 = 4.5, r[3].sym_x100 = 1.5;
    fmap_eval_summarize(&s, r, 4);
    assert_int_equal(s.n_sym, 3);
    assert_int_equal(s.n_flipped, 1);
    assert_true(fabs(s.sym_aware_mean_x100 - (1.0 + 4.0 + 1.5) / 3) < 1e-12);
    assert_true(fabs(s.mean_x100 - 4.25) < 1e-12);  // the plain mean is unchanged
    assert_int_equal(fmap_eval_write_pairs_csv(path, r, 4, &err), 0);
    f = fopen(path, "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "source,target,error_x100,seconds,error_sym_x100\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "a,b,1.000000,0.500000,40.000000\n");
    assert_non_null(fgets(line, sizeof line, f));
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "b,c,2.000000,0.750000,\n");  // unknown: empty
    fclose(f);
    remove(path);

    double thr[3] = {0, 0.1, 0.2}, pck[3] = {0.1, 0.5, 0.9};
    snprintf(path, sizeof path, "%s/pck.csv", dir);
    assert_int_equal(fmap_eval_write_pck_csv(path, thr, pck, 3, &err), 0);
    f = fopen(path, "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    assert_string_equal(line, "threshold,pck\n");
    rows = 0;
    while (fgets(line, sizeof line, f)) {
        double t, v;
        assert_int_equal(sscanf(line, "%lf,%lf", &t, &v), 2);
        assert_true(fabs(t - thr[rows]) < 1e-9 && fabs(v - pck[rows]) < 1e-9);
        rows++;
    }
    fclose(f);
    assert_int_equal(rows, 3);
    remove(path);
    rmdir(dir);

    // Unwritable destination: an error naming the path, nothing left behind.
    assert_int_equal(fmap_eval_write_pairs_csv("/nonexistent_dir_dfm/x.csv", r, 4, &err), -1);
    assert_non_null(strstr(err.msg, "/nonexistent_dir_dfm/x.csv"));
    // The table prints without crashing and names the mean.
    char buf[4096];
    FILE *mf = fmemopen(buf, sizeof buf, "w");
    fmap_eval_summarize(&s, r, 4);
    fmap_eval_print_table(mf, "t", &s, thr, pck, 3);
    fclose(mf);
    assert_non_null(strstr(buf, "mean geodesic error x100   4.250"));
    assert_non_null(strstr(buf, "left-right flipped pairs   1 of 3"));
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_map_scores_zero),
        cmocka_unit_test(test_best_vertex_map_is_optimal),
        cmocka_unit_test(test_faust_ground_truth_floor),
        cmocka_unit_test(test_faust_mirrored_map),
        cmocka_unit_test(test_pck_monotone),
        cmocka_unit_test(test_csv_and_summary),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
