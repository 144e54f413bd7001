// bench/run first_map --dir DIR [--nu 64,128] [--dims 35,50,128] [--cache CDIR] [--threads T]
//                     [--fmap NU:C] [--no-brute] [--tree-max-dim D]
//
// The first point map of a match (fmap_pointmap_from_C on a fitted C, the search of `dfm match`,
// `dfm match --model` and `dfm eval` before any ZoomOut) in the spectral dimension the map has:
// 35 (the axiomatic match), 50 (fmap.k of the shipped checkpoints), 128 (their eigenbasis), on
// the generated pairs that `bench_large_mesh --nu NU --write-only --dir DIR` writes
// (DIR/off/nu<NU>_a.off, _b.off; 40,962 vertices at nu 64, 163,842 at 128). Per size the pair is
// read with K = the largest dim eigenpairs (from the operator cache CDIR when given, e.g. after
// `dfm precompute DIR/off/nu128_a.off DIR/off/nu128_b.off --k 128 --cache CDIR`), then per dim
// the axiomatic fit C (k = dim, the defaults of `dfm match`; the "first map" C: small rows, so
// the distances are concentrated, see fmap/nn_tree.h) and the search of target vertices for
// every source vertex's embedding, three ways: the float-GEMM brute force with its rigorous
// rounding bound (fmap_nn_search), the tree of local frames (fmap_nn_search_tree), and the search of
// fmap_pointmap_from_C (fmap_nn_search_auto: builds the tree, probes 256 queries, then searches
// the tree or runs the brute force by the cost rule of fmap/nn_tree.h; "rule" below, with
// its probe's nodes per query). The three maps must be equal (else the benchmark fails). --fmap NU:C also
// searches with the functional map C of `dfm match --model ... --fmap-out C` on that pair (the
// model's own first map; its bases must be this K, so use a cache filled at the checkpoint's K).
// --no-brute skips the brute force (sizes where it takes too long), then only the tree and the
// rule are compared; --tree-max-dim D skips the plain tree search above dim D (0 s printed).
// Printed per (size, dim): process CPU and wall seconds of each search, the tree's nodes and
// exact rows per query, and the concentration of the distances (mean share of the references
// within 1% of the nearest distance, over 64 evenly spaced queries).
// Last line: "bench first_map: V=... dims=... brute_cpu_s=... tree_cpu_s=... rule_cpu_s=...
//             rule=... probe_nodes=... nodes_per_q=... near1pct=..." (lists in table order).
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/fmap_file.h"
#include "fmap/nn_dist.h"
#include "fmap/nn_search.h"
#include "fmap/nn_tree.h"
#include "fmap/pointmap.h"
#include "geom/blas_fixed.h"
#include "train/demo_data.h"

#define MAX_SIZES BENCH_LIST_MAX
#define MAX_DIMS BENCH_LIST_MAX
#define MAX_ROWS (MAX_SIZES * (MAX_DIMS + 1))

typedef struct Row {
    int nv, dim, model;  // model: the C of --fmap
    double cpu[3], wall[3];  // brute, tree, rule (s)
    double nodes_q, rows_q, near1, probe_nodes;
    int rule_tree;
} Row;

// Mean over 64 evenly spaced queries of the share of references r with ‖q − r‖ ≤ 1.01 min‖q − r'‖.
static double concentration(const double *q, int nq, int ldq, const double *ref, int nr, int dim) {
    double *d = malloc(sizeof(double) * (size_t)nr);
    if (!d) return NAN;
    double share = 0.0;
    const int ns = 64;
    for (int s = 0; s < ns; s++) {
        const double *a = q + (size_t)(s * (nq / ns)) * ldq;
        double dmin = INFINITY;
        for (int j = 0; j < nr; j++) {
            d[j] = sqrt(row_dist2(a, ref + (size_t)j * dim, dim));
            dmin = d[j] < dmin ? d[j] : dmin;
        }
        int c = 0;
        for (int j = 0; j < nr; j++) c += d[j] <= 1.01 * dmin;
        share += (double)c / nr;
    }
    free(d);
    return share / ns;
}

// The three searches for C (k_y, k_x): x = target (references), y = source (queries).
static int run_searches(Row *r, const double *c, int k_y, int k_x, const FmapBasis *x, const FmapBasis *y,
                        int brute, int tree_max_dim, DfmError *err) {
    const int nx = x->nv, ny = y->nv;
    double *emb = malloc(sizeof(double) * (size_t)nx * k_y);  // (V_x, k_y) = Φ_x Cᵀ, as pointmap.c
    int *map[3] = {malloc(sizeof(int) * (size_t)ny), malloc(sizeof(int) * (size_t)ny),
                   malloc(sizeof(int) * (size_t)ny)};
    if (!emb || !map[0] || !map[1] || !map[2]) {
        free(emb), free(map[0]), free(map[1]), free(map[2]);
        return dfm_error_set(err, "bench first_map: out of memory");
    }
    blas_fixed_dgemm(0, 1, nx, k_y, k_x, 1.0, x->evecs, x->ld, c, k_x, 0.0, emb, k_y);
    int rc = 0;
    FmapNNTreeStats st = {0};
    FmapNNAutoInfo info = {0};
    for (int w = 0; w < 3 && !rc; w++) {
        if ((w == 0 && !brute) || (w == 1 && k_y > tree_max_dim)) continue;
        double t0 = dfm_now_ms(), c0 = dfm_cpu_ms();
        if (w == 0) rc = fmap_nn_search(map[0], NULL, y->evecs, ny, y->ld, emb, nx, k_y, k_y, err);
        else if (w == 1) rc = fmap_nn_search_tree(map[1], NULL, y->evecs, ny, y->ld, emb, nx, k_y, k_y, NULL, &st, err);
        else rc = fmap_nn_search_auto(map[2], NULL, y->evecs, ny, y->ld, emb, nx, k_y, k_y, &info, err);
        r->cpu[w] = (dfm_cpu_ms() - c0) / 1e3, r->wall[w] = (dfm_now_ms() - t0) / 1e3;
    }
    if (!rc) {
        r->nodes_q = (double)st.nodes / ny, r->rows_q = (double)st.rows / ny;
        r->rule_tree = info.tree, r->probe_nodes = info.probe_nodes;
        r->near1 = concentration(y->evecs, ny, y->ld, emb, nx, k_y);
        for (int w = brute ? 0 : 1; w < 2 && !rc; w++)
            if ((w == 0 || k_y <= tree_max_dim) && memcmp(map[w], map[2], sizeof(int) * (size_t)ny))
                rc = dfm_error_set(err, "bench first_map: V=%d dim=%d: the %s's map differs from fmap_nn_search_auto's",
                                   nx, k_y, w ? "tree" : "brute force");
        if (brute && k_y <= tree_max_dim && !rc && memcmp(map[0], map[1], sizeof(int) * (size_t)ny))
            rc = dfm_error_set(err, "bench first_map: V=%d dim=%d: tree and brute force differ", nx, k_y);
    }
    free(emb), free(map[0]), free(map[1]), free(map[2]);
    return rc;
}

// --fmap NU:C: the size whose pair C belongs to, and the file (the option's target: FmapArg).
typedef struct FmapArg {
    int nu;
    const char *path;
} FmapArg;

static int fmap_arg_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;  // cli_parse's message: "--fmap needs <what> (got 'VALUE')"
    FmapArg *a = o->target;
    char *end;
    long nu = strtol(value, &end, 10);
    if (end == value || *end != ':' || !end[1] || nu < 4 || nu > DEMO_FREQ_MAX) return -1;
    a->nu = (int)nu, a->path = end + 1;
    return 0;
}

int main(int argc, char **argv) {
    BenchIntList nus = {.v = {64, 128}, .n = 2, .lo = 4, .hi = DEMO_FREQ_MAX};
    BenchIntList dims = {.v = {35, 50, 128}, .n = 3, .lo = 2, .hi = 1000};
    int threads = 2, tree_max_dim = 1 << 20;
    bool no_brute = false;
    FmapArg fm = {.nu = -1};
    const char *dir = NULL, *cache_dir = NULL;
    const CliOption options[] = {
        {"dir", 0, CLI_STRING, &dir, "DIR", "the pairs (required; from: bench/run large_mesh --nu 64,128 --write-only --dir DIR)",
         .what = "a directory"},
        {"nu", 0, CLI_CALL, &nus, "NU1,NU2,...", "the sizes (default 64,128: 40,962 and 163,842 vertices)",
         .call = bench_int_list_option, .what = "up to 16 comma-separated integers in [4, 320]"},
        {"dims", 0, CLI_CALL, &dims, "D1,D2,...", "the spectral dimensions (default 35,50,128)",
         .call = bench_int_list_option, .what = "up to 16 comma-separated integers in [2, 1000]"},
        {"cache", 0, CLI_STRING, &cache_dir, "CDIR", "the operator cache to read the eigenbases from", .what = "a directory"},
        {"threads", 0, CLI_INT, &threads, "T", "OpenMP threads (default 2)", .lo = 1, .hi = 1024},
        {"fmap", 0, CLI_CALL, &fm, "NU:C", "also search with the functional map file C on size NU's pair",
         .call = fmap_arg_option, .what = "NU:FILE with NU in [4, 320]"},
        {"no-brute", 0, CLI_FLAG, &no_brute, NULL, "skip the brute force", .what = NULL},
        {"tree-max-dim", 0, CLI_INT, &tree_max_dim, "D", "skip the plain tree search above dim D", .lo = 0, .hi = 1 << 20},
    };
    int prc = bench_parse_options("first_map", "--dir DIR [--nu 64,128] [--dims 35,50,128] [--cache CDIR] [--threads T] "
                                  "[--fmap NU:C] [--no-brute] [--tree-max-dim D]",
                                  "The first point map of a match on large generated pairs: the brute force, the tree of "
                                  "local frames and fmap_pointmap_from_C's choice, which must give the same map.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    if (!dir) {
        fprintf(stderr, "bench first_map: --dir DIR is required (DIR from: bench/run large_mesh --nu 64,128 --write-only --dir DIR)\n");
        return 2;
    }
    const int n_nu = nus.n, n_dim = dims.n, brute = !no_brute, fmap_nu = fm.nu;
    const char *fmap_path = fm.path;
    omp_set_num_threads(threads);
    int kmax = 0;
    for (int d = 0; d < n_dim; d++) kmax = dims.v[d] > kmax ? dims.v[d] : kmax;
    FmapFile ff = {0};
    DfmError err = {0};
    if (fmap_path && fmap_file_read(&ff, fmap_path, &err)) {
        fprintf(stderr, "bench first_map: %s\n", err.msg);
        return 1;
    }
    if (fmap_path && (ff.rows > kmax || ff.cols > kmax)) kmax = ff.rows > ff.cols ? ff.rows : ff.cols;
    Row rows[MAX_ROWS];
    int n_rows = 0;
    printf("first point map, process CPU s (wall s), %d threads, OPENBLAS_CORETYPE=%s\n", threads,
           getenv("OPENBLAS_CORETYPE") ? getenv("OPENBLAS_CORETYPE") : "(unset)");
    printf("%9s %4s %6s %16s %16s %16s %5s %7s %9s %9s %7s\n", "V", "dim", "C", "brute force", "tree", "rule",
           "rule", "probe", "nodes/q", "rows/q", "near1%");
    for (int s = 0; s < n_nu; s++) {
        char pa[4200], pb[4200];
        snprintf(pa, sizeof pa, "%s/off/nu%d_a.off", dir, nus.v[s]);
        snprintf(pb, sizeof pb, "%s/off/nu%d_b.off", dir, nus.v[s]);
        AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
        sp.k_eig = kmax;
        sp.wks_k = 35;
        sp.nn_clusters = -1;
        OpCacheConfig cache;
        op_cache_default_config(&cache);
        cache.dir = cache_dir;
        cache.enabled = cache_dir != NULL;
        sp.cache = &cache;
        AxiomaticShape src, tgt;
        if (fmap_axiomatic_shape_load_pair(&src, &tgt, pa, pb, &sp, NULL, &err)) {
            fprintf(stderr, "bench first_map: %s\n", err.msg);
            return 1;
        }
        FmapBasis bx = fmap_axiomatic_basis(&tgt), by = fmap_axiomatic_basis(&src);
        const int n_c = n_dim + (fmap_path && fmap_nu == nus.v[s]);
        for (int d = 0; d < n_c && n_rows < MAX_ROWS; d++) {
            Row *r = &rows[n_rows];
            memset(r, 0, sizeof *r);
            r->nv = tgt.ops.nv;
            int rc;
            if (d < n_dim) {
                r->dim = dims.v[d];
                AxiomaticParams fp = fmap_axiomatic_defaults();
                fp.k = dims.v[d];
                double *c = malloc(sizeof(double) * (size_t)fp.k * fp.k);  // (k, k) C_{tgt→src}
                rc = !c ? dfm_error_set(&err, "bench first_map: out of memory")
                        : fmap_axiomatic_fit(c, &bx, &by, tgt.descr, src.descr, src.p, &tgt.mesh, &src.mesh, &fp, &err);
                if (!rc) rc = run_searches(r, c, fp.k, fp.k, &bx, &by, brute, tree_max_dim, &err);
                free(c);
            } else {
                r->dim = ff.rows, r->model = 1;  // C (k_src, k_tgt): takes TGT coefficients to SRC
                rc = run_searches(r, ff.c, ff.rows, ff.cols, &bx, &by, brute, tree_max_dim, &err);
            }
            if (rc) {
                fprintf(stderr, "bench first_map: %s\n", err.msg);
                return 1;
            }
            printf("%9d %4d %6s %7.2f (%6.2f) %7.2f (%6.2f) %7.2f (%6.2f) %5s %7.0f %9.0f %9.0f %7.1f\n", r->nv, r->dim,
                   r->model ? "model" : "fit", r->cpu[0], r->wall[0], r->cpu[1], r->wall[1], r->cpu[2], r->wall[2],
                   r->rule_tree ? "tree" : "brute", r->probe_nodes, r->nodes_q, r->rows_q, 100.0 * r->near1);
            fflush(stdout);
            n_rows++;
        }
        fmap_axiomatic_shape_free(&src), fmap_axiomatic_shape_free(&tgt);
    }
    free(ff.c);
    printf("\nbench first_map: V=");
    for (int i = 0; i < n_rows; i++) printf("%s%d", i ? "," : "", rows[i].nv);
    printf(" dims=");
    for (int i = 0; i < n_rows; i++) printf("%s%d%s", i ? "," : "", rows[i].dim, rows[i].model ? "m" : "");
    const char *key[3] = {"brute_cpu_s", "tree_cpu_s", "rule_cpu_s"};
    for (int w = 0; w < 3; w++) {
        printf(" %s=", key[w]);
        for (int i = 0; i < n_rows; i++) printf("%s%.2f", i ? "," : "", rows[i].cpu[w]);
    }
    printf(" rule=");
    for (int i = 0; i < n_rows; i++) printf("%s%s", i ? "," : "", rows[i].rule_tree ? "tree" : "brute");
    printf(" probe_nodes=");
    for (int i = 0; i < n_rows; i++) printf("%s%.0f", i ? "," : "", rows[i].probe_nodes);
    printf(" nodes_per_q=");
    for (int i = 0; i < n_rows; i++) printf("%s%.0f", i ? "," : "", rows[i].nodes_q);
    printf(" near1pct=");
    for (int i = 0; i < n_rows; i++) printf("%s%.1f", i ? "," : "", 100.0 * rows[i].near1);
    printf("\n");
    return 0;
}
