// Heat geodesics on a real FAUST_r shape (normalised to unit area): bounded by the chord
// (Euclidean distance, a lower bound of any surface path) and by Dijkstra on the edge graph
// (an upper bound of the geodesic up to the heat method's error), nearly symmetric, zero at the
// source. (The evaluation workload, every vertex a source, is timed by bench/run heat_geodesics.)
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
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "test_util.h"

static const char *g_data;

// Dijkstra over mesh edges from src: out (V).
static void dijkstra(const Mesh *m, int src, double *out) {
    int nv = m->nv;
    // Adjacency (with duplicates; harmless).
    int *deg = calloc(nv + 1, sizeof(int));
    for (int f = 0; f < m->nf; f++)
        for (int c = 0; c < 3; c++) deg[m->faces[3 * f + c] + 1] += 2;
    for (int v = 0; v < nv; v++) deg[v + 1] += deg[v];
    int *adj = malloc(sizeof(int) * deg[nv]), *fill = malloc(sizeof(int) * nv);
    memcpy(fill, deg, sizeof(int) * nv);
    for (int f = 0; f < m->nf; f++)
        for (int c = 0; c < 3; c++) {
            int a = m->faces[3 * f + c];
            adj[fill[a]++] = m->faces[3 * f + (c + 1) % 3];
            adj[fill[a]++] = m->faces[3 * f + (c + 2) % 3];
        }
    // Binary heap of (dist, vertex) with lazy deletion.
    int cap = deg[nv] + 16, n = 0;
    double *hd = malloc(sizeof(double) * cap);
    int *hv = malloc(sizeof(int) * cap);
    for (int v = 0; v < nv; v++) out[v] = INFINITY;
    out[src] = 0;
    hd[0] = 0;
    hv[0] = src;
    n = 1;
    while (n) {
        double d = hd[0];
        int u = hv[0];
        n--;
        hd[0] = hd[n];
        hv[0] = hv[n];
        for (int i = 0;;) {  // sift down
            int l = 2 * i + 1, r = l + 1, s = i;
            if (l < n && hd[l] < hd[s]) s = l;
            if (r < n && hd[r] < hd[s]) s = r;
            if (s == i) break;
            double td = hd[i];
            hd[i] = hd[s];
            hd[s] = td;
            int tv = hv[i];
            hv[i] = hv[s];
            hv[s] = tv;
            i = s;
        }
        if (d > out[u]) continue;
        for (int p = deg[u]; p < deg[u + 1]; p++) {
            int w = adj[p];
            const double *a = m->verts + 3 * u, *b = m->verts + 3 * w;
            double nd = d + sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                 (a[2] - b[2]) * (a[2] - b[2]));
            if (nd < out[w]) {
                out[w] = nd;
                int i = n++;
                hd[i] = nd;
                hv[i] = w;
                while (i > 0 && hd[(i - 1) / 2] > hd[i]) {  // sift up
                    int p2 = (i - 1) / 2;
                    double td = hd[i];
                    hd[i] = hd[p2];
                    hd[p2] = td;
                    int tv = hv[i];
                    hv[i] = hv[p2];
                    hv[p2] = tv;
                    i = p2;
                }
            }
        }
    }
    free(deg);
    free(adj);
    free(fill);
    free(hd);
    free(hv);
}

static void load_mesh(Mesh *m, const char *name) {
    char p[1024];
    snprintf(p, sizeof p, "%s/FAUST_r/off/%s", g_data, name);
    DfmError err = {0};
    if (mesh_read(p, m, &err)) fail_msg("%s", err.msg);
    assert_int_equal(mesh_normalize(m, NULL, &err), 0);
}

static void test_bounds_and_symmetry(void **state) {
    (void)state;
    Mesh m = {0};
    load_mesh(&m, "tr_reg_000.off");
    DfmError err = {0};
    SparseD L = {0};
    double *mass = malloc(sizeof(double) * m.nv);
    assert_int_equal(geom_cotan_laplacian(&m, &L, mass, &err), 0);
    HeatGeodesics *hg = heat_geodesics_init(&m, &L, mass, &err);
    assert_non_null(hg);
    enum { NS = 12 };
    int src[NS];
    for (int s = 0; s < NS; s++) src[s] = (int)((s * 2654435761u) % (unsigned)m.nv);
    double *d = malloc(sizeof(double) * NS * m.nv), *dj = malloc(sizeof(double) * m.nv);
    assert_int_equal(heat_geodesics_distances(hg, src, NS, d, &err), 0);
    double below_chord = 0, ratio_dj = 0, worst_over_dj = 0;
    long n_short = 0;
    long cnt = 0;
    for (int s = 0; s < NS; s++) {
        dijkstra(&m, src[s], dj);
        const double *p = m.verts + 3 * src[s];
        for (int v = 0; v < m.nv; v++) {
            const double *q = m.verts + 3 * v;
            double chord = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
            double dv = d[(size_t)s * m.nv + v];
            assert_true(isfinite(dv) && dv >= 0);
            if (v == src[s]) assert_true(dv == 0.0);
            if (chord < 0.05) continue;  // a few edge lengths (h ≈ 0.02)
            below_chord = fmax(below_chord, (chord - dv) / chord);
            if (chord - dv > 0.02 * chord) n_short++;
            ratio_dj += dv / dj[v];
            worst_over_dj = fmax(worst_over_dj, dv / dj[v] - 1);
            cnt++;
        }
    }
    ratio_dj /= cnt;
    double asym = 0;
    for (int s = 0; s + 1 < NS; s++) {
        double a = d[(size_t)s * m.nv + src[s + 1]], b = d[(size_t)(s + 1) * m.nv + src[s]];
        asym = fmax(asym, fabs(a - b) / fmax(a, b));
    }
    print_message("FAUST tr_reg_000 V=%d: %ld of %ld distances more than 2%% below the chord (max %.2f%%), mean "
                  "heat/Dijkstra %.4f, max excess over Dijkstra %.2f%%, max asymmetry %.2f%%\n",
                  m.nv, n_short, cnt, 100 * below_chord, ratio_dj, 100 * worst_over_dj, 100 * asym);
    // Shorter than the straight line only near the source (within ~5h, where the smoothed
    // point source dominates), and rarely: measured 57 of 58869 by > 2%, at most 9.9%.
    assert_true(n_short <= cnt / 200);
    assert_true(below_chord < 0.15);
    assert_true(ratio_dj > 0.85 && ratio_dj < 1.0);    // shorter than edge paths on average
    assert_true(worst_over_dj < 0.15);  // measured 10.6%
    assert_true(asym < 0.05);
    free(d);
    free(dj);
    free(mass);
    sparse_free(&L);
    heat_geodesics_free(hg);
    mesh_free(&m);
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bounds_and_symmetry),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
