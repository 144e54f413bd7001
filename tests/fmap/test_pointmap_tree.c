// The exact tree search (fmap/nn_tree.h, local principal frames) against the brute force
// fmap_nn_search: the same neighbours, ties included, on synthetic rows (near-ties at every
// scale, exact duplicates, a large offset, queries far from every reference as in a first
// point map, references thin in most directions as in a model's first map, dim below, at and
// above a node's frame, tiny sets), with and without guesses, for 1 and 2 threads; every
// node's lower bound against the exact distance to its nearest row (a wrong bound fails here
// even where the search would still find the answer); the tree path of fmap_pointmap_from_C
// (V ≥ FMAP_NN_TREE_MIN_REFS) on a smooth synthetic embedding; a real FAUST_r pair's first
// point map. The linear-time warm-search clusters (fmap/nn_cells.h): a partition, exactly
// fmap_nn_clusters_build's for one chunk, and the warm search with them equal to the brute
// force (all-zero and near guesses). fmap_nn_search_auto's choice between the tree and the
// brute force (the probe and the cost rule) and its map. Clear errors on bad input.
// tools/test.sh reruns this under every OpenBLAS kernel the CPU has.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "core/rng.h"
#include "fmap/axiomatic.h"
#include "fmap/nn_cells.h"
#include "fmap/nn_tree.h"
#include "fmap/pointmap.h"
#include "geom/blas_fixed.h"
#include "test_util.h"

static const char *g_data;
static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

// Rows near a smooth closed surface in R^dim (a spectral embedding is one), scale `scale`, plus
// `offset` on every coordinate; near-duplicates (1e-9 apart) and exact duplicates.
static void make_rows(double *r, int n, int dim, double scale, double offset, Rng *rng) {
    for (int j = 0; j < n; j++) {
        const double s = 6.283 * rng_uniform(rng), t = 3.1416 * rng_uniform(rng);
        for (int u = 0; u < dim; u++)
            r[(size_t)j * dim + u] = offset + scale * (sin((u % 5 + 1) * s + u) * cos((u % 3 + 1) * t) +
                                                       0.01 * rng_normal(rng));
    }
    for (int j = 0; j + 1 < n && j < 30; j += 2)
        for (int u = 0; u < dim; u++) r[(size_t)(j + 1) * dim + u] = r[(size_t)j * dim + u] + 1e-9 * rng_normal(rng);
    if (n > 40)
        for (int u = 0; u < dim; u++) r[(size_t)39 * dim + u] = r[(size_t)35 * dim + u];
}

// The references of a model's first point map: coordinate u (of the smooth rows about
// `offset`) scaled by 2·0.9^u, so the cloud is thin in its trailing directions, where isotropic
// queries lie far outside it (Φ_x Cᵀ against Φ_y for the C of faust_r_wtfm).
static void anisotropic(double *r, int n, int dim, double offset) {
    for (int j = 0; j < n; j++)
        for (int u = 0; u < dim; u++) {
            double *x = &r[(size_t)j * dim + u];
            *x = offset + (*x - offset) * 2.0 * pow(0.9, u);
        }
}

// kind 0: queries are references plus jitter from 0 to 1e-8 (near-ties at all scales), copies
// of the duplicated row 35, or random; kind 1: queries far from the reference cloud (norm ~6
// against references of norm ~0.4, the first point map of a fitted, shrunk C); kind 2: the
// references thin in their trailing directions (anisotropic), the queries isotropic noise.
static void check_same_as_brute(int nq, int nr, int dim, double offset, int kind) {
    Rng rng;
    rng_seed(&rng, (uint64_t)(nq * 131 + nr * 7 + dim * 3 + kind));
    double *r = malloc(sizeof(double) * nr * dim), *q = malloc(sizeof(double) * nq * dim);
    make_rows(r, nr, dim, kind == 1 ? 0.07 : 1.0, offset, &rng);
    if (kind == 2) anisotropic(r, nr, dim, offset);
    for (int i = 0; i < nq; i++) {
        int src = (int)rng_below(&rng, (uint64_t)nr);
        if (i % 7 == 0 && nr > 40) src = 35;
        const double jit = i % 4 == 0 ? 0.0 : pow(10.0, -(double)(i % 9));
        for (int u = 0; u < dim; u++) {
            double v;
            if (kind >= 1) v = offset + rng_normal(&rng);
            else if (i % 5 == 4) v = offset + rng_normal(&rng);
            else v = r[(size_t)src * dim + u] + jit * rng_normal(&rng);
            q[(size_t)i * dim + u] = v;
        }
    }
    int *ref = malloc(sizeof(int) * nq), *nn = malloc(sizeof(int) * nq), *guess = malloc(sizeof(int) * nq);
    double *d_ref = malloc(sizeof(double) * nq), *d_nn = malloc(sizeof(double) * nq);
    DfmError err = {0};
    assert_int_equal(fmap_nn_search(ref, d_ref, q, nq, dim, r, nr, dim, dim, &err), 0);
    const int max_threads = omp_get_max_threads();
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        for (int g = 0; g < 4; g++) {  // no guess, random guesses, a wrong neighbour, all 0
            for (int i = 0; i < nq; i++)
                guess[i] = g == 1 ? (int)rng_below(&rng, (uint64_t)nr) : g == 2 ? (ref[i] + 1) % nr : 0;
            FmapNNTreeStats st;
            assert_int_equal(fmap_nn_search_tree(nn, d_nn, q, nq, dim, r, nr, dim, dim, g ? guess : NULL, &st, &err),
                             0);
            int mism = 0;
            for (int i = 0; i < nq; i++) mism += nn[i] != ref[i] || d_nn[i] != d_ref[i];
            if (mism)
                fprintf(stderr, "nq=%d nr=%d dim=%d offset=%g kind %d guess %d threads %d: %d mismatches\n", nq, nr,
                        dim, offset, kind, g, threads, mism);
            assert_int_equal(mism, 0);
        }
        // In place (nn aliasing guess).
        for (int i = 0; i < nq; i++) nn[i] = (ref[i] + 3) % nr;
        assert_int_equal(fmap_nn_search_tree(nn, NULL, q, nq, dim, r, nr, dim, dim, nn, NULL, &err), 0);
        assert_memory_equal(nn, ref, sizeof(int) * nq);
    }
    omp_set_num_threads(max_threads);
    free(r), free(q), free(ref), free(nn), free(guess), free(d_ref), free(d_nn);
}

static void test_tree_matches_brute_force(void **state) {
    (void)state;
    check_same_as_brute(1, 1, 1, 0.0, 0);
    check_same_as_brute(7, 3, 2, 0.0, 0);
    check_same_as_brute(50, 17, 5, 0.0, 0);  // one leaf
    for (int kind = 0; kind < 3; kind++) {
        check_same_as_brute(300, 1200, 3, 0.0, kind);
        check_same_as_brute(300, 1500, 7, 0.0, kind);    // dim = a node's frame: complete
        check_same_as_brute(300, 1500, 8, 0.0, kind);    // one direction outside it
        check_same_as_brute(300, 3000, 50, 0.0, kind);   // fmap.k of the checkpoints
        check_same_as_brute(400, 3000, 35, 0.0, kind);   // the first point map's shape
        check_same_as_brute(300, 2000, 32, 0.0, kind);   // dim = the frame width
        check_same_as_brute(200, 1500, 111, 0.0, kind);  // beyond it: the bound outside the frame
        check_same_as_brute(200, 1100, 20, 100.0, kind); // large offset
    }
}

// Every node's lower bound (fmap_nn_tree_node_bound2, the one the search prunes with) is at
// most the exact distance to the nearest of its rows plus the search's slack, on smooth,
// shrunk and anisotropic rows, rows in a 3-dimensional subspace (no residual) and a large
// offset, in dimensions below, at and above a node's frame; and it prunes: on the anisotropic
// rows in dim 50, queries near rows open far fewer nodes than the tree has.
static void check_node_bounds(int n, int dim, int kind, double offset) {
    Rng rng;
    rng_seed(&rng, (uint64_t)(n * 17 + dim * 5 + kind));
    double *r = malloc(sizeof(double) * n * dim), *q = malloc(sizeof(double) * dim);
    make_rows(r, n, dim, kind == 1 ? 0.07 : 1.0, offset, &rng);
    if (kind == 2) anisotropic(r, n, dim, offset);
    if (kind == 3)
        for (int j = 0; j < n; j++)
            for (int u = 3; u < dim; u++) r[(size_t)j * dim + u] = offset;
    FmapNNTree t;
    DfmError err = {0};
    assert_int_equal(fmap_nn_tree_build(&t, r, n, dim, dim, &err), 0);
    int positive = 0, total = 0;
    for (int s = 0; s < 24; s++) {
        // Queries: a row, a row plus a small or a large step, isotropic noise about the offset.
        const int j = (int)rng_below(&rng, (uint64_t)n);
        const double step = s % 4 == 0 ? 0.0 : s % 4 == 1 ? 1e-6 : s % 4 == 2 ? 0.3 : -1.0;
        double qn2 = 0.0;
        for (int u = 0; u < dim; u++) {
            q[u] = step < 0 ? offset + rng_normal(&rng) : r[(size_t)j * dim + u] + step * rng_normal(&rng);
            qn2 += q[u] * q[u];
        }
        const double tol = 1e-9 * (sqrt(qn2) + 3.0 * t.rmax);
        for (int node = 0; node < t.n_nodes; node++) {
            double dmin = INFINITY;
            for (int p = t.lo[node]; p < t.hi[node]; p++) {
                const double *x = r + (size_t)t.order[p] * dim;
                double d = 0.0;
                for (int u = 0; u < dim; u++) d += (q[u] - x[u]) * (q[u] - x[u]);
                dmin = d < dmin ? d : dmin;
            }
            const double b = fmap_nn_tree_node_bound2(&t, q, node), lim = sqrt(dmin) + tol;
            if (!(b <= lim * lim))
                fprintf(stderr, "n=%d dim=%d kind %d query %d node %d [%d, %d): bound %.17g > nearest %.17g\n", n,
                        dim, kind, s, node, t.lo[node], t.hi[node], b, dmin);
            assert_true(b <= lim * lim);
            positive += b > 0.0, total++;
        }
    }
    assert_true(isnan(fmap_nn_tree_node_bound2(&t, q, t.n_nodes)));
    assert_true(2 * positive > total);  // the bounds are not trivially 0
    if (kind == 2 && dim == 50 && offset == 0.0) {
        double *qs = malloc(sizeof(double) * 200 * dim);
        int *nn = malloc(sizeof(int) * 200);
        for (int i = 0; i < 200; i++)  // near the rows: a bound that does not prune opens them all
            for (int u = 0; u < dim; u++) qs[(size_t)i * dim + u] = r[(size_t)(i * 13 % n) * dim + u] + 0.01 * rng_normal(&rng);
        FmapNNTreeStats st;
        assert_int_equal(fmap_nn_tree_search(nn, NULL, &t, qs, 200, dim, NULL, &st, &err), 0);
        const double per_q = (double)st.nodes / 200;
        if (!(per_q < 0.5 * t.n_nodes)) fprintf(stderr, "%.0f nodes per query of %d\n", per_q, t.n_nodes);
        assert_true(per_q < 0.5 * t.n_nodes);  // 54 of 127 (a bound of 0 opens every node)
        free(qs), free(nn);
    }
    fmap_nn_tree_free(&t);
    free(r), free(q);
}

static void test_node_bounds(void **state) {
    (void)state;
    const int dims[] = {3, 7, 8, 35, 50, 128};
    for (int kind = 0; kind < 4; kind++)
        for (int d = 0; d < 6; d++) check_node_bounds(sanitizer() && dims[d] != 50 ? 800 : 3000, dims[d], kind, 0.0);
    check_node_bounds(2000, 20, 0, 100.0);
    check_node_bounds(2000, 50, 2, -30.0);
}

// Exact ties: every reference row equal (ties to index 0), and two coinciding groups.
static void test_ties(void **state) {
    (void)state;
    enum { N = 300, D = 4 };
    double r[N * D], q[3 * D] = {0.3, 0.1, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0, -1.0, 2.0, 0.5, 0.0};
    for (int j = 0; j < N; j++)
        for (int u = 0; u < D; u++) r[j * D + u] = j % 2 ? 1.0 : 0.0;
    int nn[3], ref[3];
    DfmError err = {0};
    assert_int_equal(fmap_nn_search(ref, NULL, q, 3, D, r, N, D, D, &err), 0);
    assert_int_equal(fmap_nn_search_tree(nn, NULL, q, 3, D, r, N, D, D, NULL, NULL, &err), 0);
    assert_memory_equal(nn, ref, sizeof nn);
    assert_int_equal(nn[0], 0);
    assert_int_equal(nn[1], 1);
    int guess[3] = {N - 1, N - 2, N - 1};
    assert_int_equal(fmap_nn_search_tree(nn, NULL, q, 3, D, r, N, D, D, guess, NULL, &err), 0);
    assert_memory_equal(nn, ref, sizeof nn);
}

// fmap_pointmap_from_C on bases large enough for its tree path: the same map as fmap_nn_search
// on the same embedding, for 1 and 2 threads.
static void test_pointmap_tree_path(void **state) {
    (void)state;
    const int nv = sanitizer() ? FMAP_NN_TREE_MIN_REFS : FMAP_NN_TREE_MIN_REFS + 5000, k = 30;
    Rng rng;
    rng_seed(&rng, 11);
    double *ex = malloc(sizeof(double) * nv * k), *ey = malloc(sizeof(double) * nv * k);
    make_rows(ex, nv, k, 1.0, 0.0, &rng);
    make_rows(ey, nv, k, 1.0, 0.0, &rng);
    double *c = malloc(sizeof(double) * k * k);  // a shrunk, perturbed identity, as a fitted C
    for (int a = 0; a < k; a++)
        for (int b = 0; b < k; b++) c[a * k + b] = (a == b ? 0.3 : 0.0) + 0.02 * rng_normal(&rng);
    FmapBasis bx = {nv, k, ex, NULL, NULL}, by = {nv, k, ey, NULL, NULL};
    int *p = malloc(sizeof(int) * nv), *ref = malloc(sizeof(int) * nv);
    double *emb = malloc(sizeof(double) * nv * k);  // Φ_x Cᵀ, formed as fmap_pointmap_from_C does
    assert_int_equal(blas_fixed_dgemm(0, 1, nv, k, k, 1.0, ex, k, c, k, 0.0, emb, k), 0);
    DfmError err = {0};
    const int max_threads = omp_get_max_threads();
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        assert_int_equal(fmap_pointmap_from_C(p, c, k, k, &bx, &by, &err), 0);
        if (threads == 1) {
            FmapNNTreeStats st;
            int *pt = malloc(sizeof(int) * nv);
            assert_int_equal(fmap_nn_search_tree(pt, NULL, ey, nv, k, emb, nv, k, k, NULL, &st, &err), 0);
            assert_int_equal(fmap_nn_search(ref, NULL, ey, nv, k, emb, nv, k, k, &err), 0);
            assert_memory_equal(pt, ref, sizeof(int) * nv);
            assert_true(st.rows < (long long)nv * nv / 20);  // far below the brute force's V²
            // fmap_pointmap_from_C's own search takes the tree here (the probe says it pays).
            FmapNNAutoInfo info;
            assert_int_equal(fmap_nn_search_auto(pt, NULL, ey, nv, k, emb, nv, k, k, &info, &err), 0);
            assert_int_equal(info.tree, 1);
            assert_true(info.probe_nodes >= 1 && fmap_nn_tree_pays(nv, info.probe_nodes));
            assert_memory_equal(pt, ref, sizeof(int) * nv);
            free(pt);
        }
        assert_memory_equal(p, ref, sizeof(int) * nv);
        if (threads == 2) {
            int *p1 = malloc(sizeof(int) * nv);
            omp_set_num_threads(1);
            assert_int_equal(fmap_pointmap_from_C(p1, c, k, k, &bx, &by, &err), 0);
            assert_memory_equal(p1, p, sizeof(int) * nv);  // thread count: bit-identical
            free(p1);
        }
    }
    omp_set_num_threads(max_threads);
    free(ex), free(ey), free(c), free(p), free(ref), free(emb);
}

// The choice of fmap_nn_search_auto (the search of fmap_pointmap_from_C): the cost rule at its
// boundary; below FMAP_NN_TREE_MIN_REFS the brute force without a probe; Gaussian noise in 128
// dimensions, where a tree cannot prune, the brute force; a first point map's shape in 30
// dimensions (queries and references near smooth surfaces, the references shrunk), the tree. Every time
// the brute force's map and distances, bit for bit, for 1 and 2 threads; the probe is the same
// for both.
static void check_auto(int nq, int nr, int dim, int kind, int want_tree) {
    Rng rng;
    rng_seed(&rng, (uint64_t)(nq + 3 * nr + 7 * dim + kind));
    double *r = malloc(sizeof(double) * nr * dim), *q = malloc(sizeof(double) * nq * dim);
    if (kind == 0) {  // noise
        for (int e = 0; e < nr * dim; e++) r[e] = rng_normal(&rng);
        for (int e = 0; e < nq * dim; e++) q[e] = rng_normal(&rng);
    } else {  // two smooth clouds, the references shrunk (the first map of a fitted C)
        make_rows(r, nr, dim, 0.3, 0.0, &rng);
        make_rows(q, nq, dim, 1.0, 0.0, &rng);
    }
    int *ref = malloc(sizeof(int) * nq), *nn = malloc(sizeof(int) * nq);
    double *d_ref = malloc(sizeof(double) * nq), *d_nn = malloc(sizeof(double) * nq);
    DfmError err = {0};
    assert_int_equal(fmap_nn_search(ref, d_ref, q, nq, dim, r, nr, dim, dim, &err), 0);
    const int max_threads = omp_get_max_threads();
    double probe1 = -1;
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        FmapNNAutoInfo info;
        memset(nn, 0xff, sizeof(int) * nq);
        assert_int_equal(fmap_nn_search_auto(nn, d_nn, q, nq, dim, r, nr, dim, dim, &info, &err), 0);
        if (info.tree != want_tree)
            fprintf(stderr, "nq=%d nr=%d dim=%d kind %d: tree=%d (probe %.0f nodes per query), expected %d\n", nq, nr,
                    dim, kind, info.tree, info.probe_nodes, want_tree);
        assert_int_equal(info.tree, want_tree);
        assert_memory_equal(nn, ref, sizeof(int) * nq);
        assert_memory_equal(d_nn, d_ref, sizeof(double) * nq);
        if (nr < FMAP_NN_TREE_MIN_REFS) assert_true(info.probe_nodes == 0.0);
        else if (threads == 1) probe1 = info.probe_nodes;
        else assert_true(info.probe_nodes == probe1);
    }
    omp_set_num_threads(max_threads);
    free(r), free(q), free(ref), free(nn), free(d_ref), free(d_nn);
}

static void test_auto_choice(void **state) {
    (void)state;
    // The rule: the tree pays when FMAP_NN_TREE_COST · nodes < nr.
    assert_int_equal(fmap_nn_tree_pays(FMAP_NN_TREE_COST * 1000, 999.5), 1);
    assert_int_equal(fmap_nn_tree_pays(FMAP_NN_TREE_COST * 1000, 1000.0), 0);
    assert_int_equal(fmap_nn_tree_pays(FMAP_NN_TREE_MIN_REFS, (double)FMAP_NN_TREE_MIN_REFS), 0);
    check_auto(300, 5000, 35, 1, 0);  // below FMAP_NN_TREE_MIN_REFS: no tree, no probe
    check_auto(sanitizer() ? 600 : 2000, FMAP_NN_TREE_MIN_REFS, 128, 0, 0);  // noise: the brute force
    check_auto(sanitizer() ? 600 : 2000, FMAP_NN_TREE_MIN_REFS + 5000, 30, 1, 1);  // a first map: the tree
    // The probe: deterministic and checked.
    enum { N = 3000, D = 6 };
    double *r = malloc(sizeof(double) * N * D);
    Rng rng;
    rng_seed(&rng, 5);
    make_rows(r, N, D, 1.0, 0.0, &rng);
    FmapNNTree t;
    DfmError err = {0};
    assert_int_equal(fmap_nn_tree_build(&t, r, N, D, D, &err), 0);
    const double a = fmap_nn_tree_probe(&t, r, N, D, 64, &err), b = fmap_nn_tree_probe(&t, r, N, D, 64, &err);
    assert_true(a >= 1.0 && a == b);
    assert_true(fmap_nn_tree_probe(&t, r, N, D, 0, &err) < 0);
    assert_non_null(strstr(err.msg, "samples=0"));
    r[(size_t)(N / 2) * D + 1] = NAN;  // row N/2 is sample 32 of 64
    DfmError err2 = {0};
    assert_true(fmap_nn_tree_probe(&t, r, N, D, 64, &err2) < 0);
    assert_non_null(strstr(err2.msg, "query row 1500 is not finite"));
    fmap_nn_tree_free(&t);
    free(r);
}

static void test_bad_input(void **state) {
    (void)state;
    double r[4 * 2] = {0, 0, 1, 0, 0, 1, 1, 1}, q[2] = {0.2, 0.1};
    int nn, guess = 4;
    DfmError err = {0};
    assert_int_equal(fmap_nn_search_tree(&nn, NULL, q, 1, 2, r, 4, 2, 2, &guess, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "guess 0 is 4"));
    dfm_error_clear(&err);
    assert_int_equal(fmap_nn_search_tree(&nn, NULL, q, 1, 1, r, 4, 2, 2, NULL, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "bad sizes"));
    dfm_error_clear(&err);
    r[5] = NAN;
    assert_int_equal(fmap_nn_search_tree(&nn, NULL, q, 1, 2, r, 4, 2, 2, NULL, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "reference row 2 is not finite"));
    dfm_error_clear(&err);
    r[5] = 1;
    q[1] = INFINITY;
    assert_int_equal(fmap_nn_search_tree(&nn, NULL, q, 1, 2, r, 4, 2, 2, NULL, NULL, &err), -1);
    assert_non_null(strstr(err.msg, "query row 0 is not finite"));
}

// The chunked clusters: a partition with each cluster's rows increasing, exactly the global
// build for one chunk, and a correct (brute-force-equal) warm search.
static void test_chunked_clusters(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 5);
    const int n = 3 * FMAP_NN_CHUNK + 17, dim = 12, nq = 500;
    double *r = malloc(sizeof(double) * n * dim), *q = malloc(sizeof(double) * nq * dim);
    make_rows(r, n, dim, 1.0, 0.0, &rng);
    for (int i = 0; i < nq * dim; i++) q[i] = r[i * 3 % (n * dim)] + 0.01 * rng_normal(&rng);
    DfmError err = {0};
    FmapNNClusters cl, g;
    assert_int_equal(fmap_nn_clusters_build_chunked(&cl, r, n, dim, dim, 20, &err), 0);
    assert_int_equal(cl.n, n);
    assert_true(cl.m > n / 40 && cl.m <= n / 10);
    char *seen = calloc((size_t)n, 1);
    for (int c = 0; c < cl.m; c++) {
        assert_true(cl.start[c + 1] > cl.start[c]);
        for (int t = cl.start[c]; t < cl.start[c + 1]; t++) {
            const int v = cl.order[t];
            assert_true(v >= 0 && v < n && !seen[v]);
            seen[v] = 1;
            assert_int_equal(cl.label[v], c);
            if (t > cl.start[c]) assert_true(cl.order[t - 1] < v);
        }
    }
    assert_int_equal(cl.start[cl.m], n);
    free(seen);
    int *ref = malloc(sizeof(int) * nq), *nn = malloc(sizeof(int) * nq), *guess = calloc((size_t)nq, sizeof(int));
    assert_int_equal(fmap_nn_search(ref, NULL, q, nq, dim, r, n, dim, dim, &err), 0);
    assert_int_equal(fmap_nn_search_warm(nn, q, nq, dim, r, n, dim, dim, &cl, guess, NULL, &err), 0);
    assert_memory_equal(nn, ref, sizeof(int) * nq);
    for (int i = 0; i < nq; i++) guess[i] = (ref[i] + 7) % n;
    assert_int_equal(fmap_nn_search_warm(nn, q, nq, dim, r, n, dim, dim, &cl, guess, NULL, &err), 0);
    assert_memory_equal(nn, ref, sizeof(int) * nq);
    fmap_nn_clusters_free(&cl);
    // One chunk: the global farthest-point build itself.
    const int small = FMAP_NN_CHUNK - 1;
    assert_int_equal(fmap_nn_clusters_build_chunked(&cl, r, small, dim, dim, 20, &err), 0);
    assert_int_equal(fmap_nn_clusters_build(&g, r, small, dim, dim, small / 20, &err), 0);
    assert_int_equal(cl.m, g.m);
    assert_memory_equal(cl.order, g.order, sizeof(int) * small);
    assert_memory_equal(cl.start, g.start, sizeof(int) * (g.m + 1));
    assert_memory_equal(cl.label, g.label, sizeof(int) * small);
    fmap_nn_clusters_free(&cl), fmap_nn_clusters_free(&g);
    assert_int_equal(fmap_nn_clusters_build_chunked(&cl, r, 4, dim, dim, 0, &err), -1);
    assert_non_null(strstr(err.msg, "bad sizes"));
    free(r), free(q), free(ref), free(nn), free(guess);
}

// A real pair's first point map (080 → 081, the axiomatic fit at k = 35): the tree gives the
// brute force's map, for 1 and 2 threads, with far fewer exact distances.
static void test_real_first_map(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    const int k = sanitizer() ? 20 : 35;
    sp.k_eig = k, sp.wks_k = k, sp.nn_clusters = -1;
    AxiomaticShape sx, sy;  // x = target, y = source
    assert_int_equal(fmap_axiomatic_shape_load(&sy, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_080.off"), &sp, &err), 0);
    assert_int_equal(fmap_axiomatic_shape_load(&sx, test_path(p, sizeof p, g_data, "FAUST_r/off/tr_reg_081.off"), &sp, &err), 0);
    FmapBasis bx = fmap_axiomatic_basis(&sx), by = fmap_axiomatic_basis(&sy);
    AxiomaticParams fp = fmap_axiomatic_defaults();
    fp.k = k;
    double *c = malloc(sizeof(double) * k * k), *emb = malloc(sizeof(double) * sx.ops.nv * k);
    assert_int_equal(fmap_axiomatic_fit(c, &bx, &by, sx.descr, sy.descr, sx.p, &sx.mesh, &sy.mesh, &fp, &err), 0);
    for (int v = 0; v < sx.ops.nv; v++)  // Φ_x Cᵀ (any rounding: both searches get the same rows)
        for (int a = 0; a < k; a++) {
            double s = 0;
            for (int b = 0; b < k; b++) s += sx.ops.evecs[(size_t)v * sx.ops.k + b] * c[a * k + b];
            emb[(size_t)v * k + a] = s;
        }
    int *ref = malloc(sizeof(int) * sy.ops.nv), *nn = malloc(sizeof(int) * sy.ops.nv);
    assert_int_equal(fmap_nn_search(ref, NULL, sy.ops.evecs, sy.ops.nv, sy.ops.k, emb, sx.ops.nv, k, k, &err), 0);
    const int max_threads = omp_get_max_threads();
    for (int threads = 1; threads <= 2; threads++) {
        omp_set_num_threads(threads);
        FmapNNTreeStats st;
        memset(nn, 0xff, sizeof(int) * sy.ops.nv);
        assert_int_equal(fmap_nn_search_tree(nn, NULL, sy.ops.evecs, sy.ops.nv, sy.ops.k, emb, sx.ops.nv, k, k, NULL, &st, &err), 0);
        assert_memory_equal(nn, ref, sizeof(int) * sy.ops.nv);
        assert_true(st.rows < (long long)sy.ops.nv * 100);
    }
    omp_set_num_threads(max_threads);
    free(c), free(emb), free(ref), free(nn);
    fmap_axiomatic_shape_free(&sx), fmap_axiomatic_shape_free(&sy);
}

int main(void) {
    const struct CMUnitTest synthetic[] = {
        cmocka_unit_test(test_tree_matches_brute_force),
        cmocka_unit_test(test_ties),
        cmocka_unit_test(test_node_bounds),
        cmocka_unit_test(test_pointmap_tree_path),
        cmocka_unit_test(test_auto_choice),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_chunked_clusters),
    };
    int rc = cmocka_run_group_tests(synthetic, NULL, NULL);
    if (rc) return rc;
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest real[] = {
        cmocka_unit_test(test_real_first_map),
    };
    return cmocka_run_group_tests(real, NULL, NULL);
}
