// bench/run axiomatic_faust [options]: the axiomatic baseline (WKS → FM → point map → ZoomOut,
// as `dfm match`) over the 190 FAUST_r test pairs (i < j among tr_reg_080–099, mapped i → j,
// evaluated on j), with the field's protocol: mean geodesic error ×100 (heat-method geodesics
// on the target, divided by √area) over the 5,000 ground-truth points.
//
// Options: --k K (35) --zoomout K0:K1 (35:110; 0:0 = off) --step S (5) --orient W (0)
//          --w-descr W --w-lap W --w-dcomm W    (defaults of fmap_axiomatic_defaults)
//          --wks-k K (= k) --pairs test|train (train: 190 pairs i < j among tr_reg_000–019, for tuning)
//          --metric geodesic|euclidean (euclidean: 3-D distance on the unit-area target, for tuning)
//          --samples N (0: ZoomOut iterations on all vertices; N: on N random vertices per shape)
//          --shapes N (20: the first N shapes of the split) --zo-lstsq 0|1 (ZoomOut fits C by
//          least squares instead of the M-orthogonal projection)
//          --variants "O:S,O:S,..." several (w_orient, ZoomOut samples) configurations on the same
//          pairs, sharing precompute and geodesic tables (default: the single --orient/--samples)
//          --targets J0:J1 only the pairs whose target index (0-based in the split) is in
//          [J0, J1] (for running shards in parallel, see bench/axiomatic_faust.sh)
//          --max-pairs N (all) --csv PREFIX (outputs PREFIX.<variant>.pairs.csv / .pck.csv;
//          default build/axiomatic_faust) --quiet
//          --threads T (1): the pairs of each target matched T at a time in parallel (OpenMP,
//          each pair single-threaded; T = 1 with OMP_NUM_THREADS=1 is the one-core figure)
//          --faust DIR: the dataset directory (off/tr_reg_XXX.off, corres/tr_reg_XXX.vts; default
//          $DFM_DATA/FAUST_r), e.g. a perturbed copy written by `dfm perturb`
//          --brute 1: ZoomOut by brute-force searches (the same maps, for timing comparisons)
//          --clusters M: clusters for ZoomOut's warm search (0: V/20, precomputed per mesh)
// Prints per-phase times, the summary before and after ZoomOut, PCK, the per-pair cost with
// the per-mesh cost amortised (pyFM's protocol) and its ratio to pyFM, and ends with
// "bench axiomatic_faust: pairs=… mesh_ms=… mesh_cpu_ms=… <variant>_mean_fm=… _mean_zo=… _median_zo=…
//  _pair_ms=… _pair_cpu_ms=… _amortised_cpu_ms=… _pyfm_ratio_cpu=… threads=… pair_wall_ms=… pyfm_ratio_wall=…".
#include <math.h>
#include <stdio.h>
#include <time.h>
#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/eval.h"
#include "geom/vts_io.h"
#include "bench/bench_util.h"

#define N_SHAPES 20
#define N_PCK 101
// The comparator, pyFM (WKS + FM + ZoomOut, Python), measured on this machine on the same 190
// pairs (issue 5; it cannot be run here without network): mean 12.6, median pair 5.0, about
// 4 s per pair (0.36 s fit + 3.6 s ZoomOut) plus 0.35 s per mesh.
#define PYFM_MEAN 12.6
#define PYFM_MEDIAN 5.0
#define PYFM_PAIR_MS 4000.0
#define PYFM_MESH_MS 350.0

// Process CPU time, ms: with OMP_NUM_THREADS=1 it is the time the work takes on one idle
// core, whatever else the machine is running (wall-clock times are also printed).

// This thread's CPU time, ms (per pair when pairs run in parallel).
static double thread_cpu_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}


// Distinct values of ids (n) into out; returns their count.
static int distinct(int *out, const int *ids, int n, int nv) {
    char *seen = calloc((size_t)nv, 1);
    int m = 0;
    for (int i = 0; i < n; i++)
        if (!seen[ids[i]]) seen[ids[i]] = 1, out[m++] = ids[i];
    free(seen);
    return m;
}

// A Euclidean "distance table" (tuning only): |x_u − x_v| on the unit-area mesh.
static int euclid_table(FmapGeoTable *tab, const Mesh *m, const int *src, int nsrc, DfmError *err) {
    float *d = malloc(sizeof(float) * (size_t)nsrc * m->nv);
    if (!d) return dfm_error_set(err, "out of memory");
    for (int r = 0; r < nsrc; r++) {
        const double *a = m->verts + 3 * src[r];
        for (int v = 0; v < m->nv; v++) {
            const double *b = m->verts + 3 * v;
            double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
            d[(size_t)r * m->nv + v] = (float)sqrt(dx * dx + dy * dy + dz * dz);
        }
    }
    int rc = fmap_geo_table_from_rows(tab, m->nv, src, nsrc, d, 1.0, err);
    free(d);
    return rc;
}

// One configuration evaluated on every pair (they share the precompute and the geodesic tables).
typedef struct Variant {
    char name[32];
    double orient;
    int samples;
    FmapPairResult *fm, *zo;             // (pairs) before / after ZoomOut
    double *fit, *p2p, *zoom, *tot, *cpu;  // (pairs) ms
    double *efm, *ezo;                   // (pairs × 5000) per-point errors
    long nfm, nzo;
} Variant;

int main(int argc, char **argv) {
    AxiomaticParams fp = fmap_axiomatic_defaults();
    int brute = 0, n_clusters = 0, pair_threads = 1;
    int k = fp.k, k0 = -1, k1 = 110, step = 5, wks_k = -1, train = 0, euclid = 0, max_pairs = 1 << 30, quiet = 0, n_samples = 0, n_shapes = N_SHAPES, zo_lstsq = 0;
    const char *csv = NULL, *variants = NULL, *faust = NULL;
    int j_lo = 1, j_hi = N_SHAPES - 1;  // target shapes (indices in the split), for sharding
    const char *pairs_arg = "test", *metric_arg = "geodesic", *zoom_arg = NULL, *targets_arg = NULL;
    bool quiet_flag = false;
    const CliOption options[] = {
        {"k", 0, CLI_INT, &k, "K", "the fit's size (default 35)", .lo = 2, .hi = 1000},
        {"zoomout", 0, CLI_STRING, &zoom_arg, "K0:K1", "ZoomOut from K0 to K1 (default 35:110; 0:0 = off)", .what = "K0:K1"},
        {"step", 0, CLI_INT, &step, "S", "ZoomOut's step (default 5)", .lo = 1, .hi = 1000},
        {"samples", 0, CLI_INT, &n_samples, "N", "ZoomOut iterations on N random vertices per shape (default 0: all)",
         .lo = 0, .hi = 1 << 30},
        {"brute", 0, CLI_INT, &brute, "0|1", "ZoomOut by brute-force searches (same maps, for timing)", .lo = 0, .hi = 1},
        {"threads", 0, CLI_INT, &pair_threads, "T", "pairs of each target matched T at a time (default 1)", .lo = 1, .hi = 1024},
        {"clusters", 0, CLI_INT, &n_clusters, "M", "clusters of ZoomOut's warm search (default 0: V/20)", .lo = 0, .hi = 1 << 30},
        {"shapes", 0, CLI_INT, &n_shapes, "N", "the first N shapes of the split (default 20)", .lo = 2, .hi = N_SHAPES},
        {"zo-lstsq", 0, CLI_INT, &zo_lstsq, "0|1", "ZoomOut fits C by least squares", .lo = 0, .hi = 1},
        {"orient", 0, CLI_REAL, &fp.w_orient, "W", "the orientation term's weight (default 0)", .lo = 0, .hi = 1e6},
        {"w-descr", 0, CLI_REAL, &fp.w_descr, "W", "descriptor preservation's weight", .lo = 0, .hi = 1e6},
        {"w-lap", 0, CLI_REAL, &fp.w_lap, "W", "Laplacian commutativity's weight", .lo = 0, .hi = 1e6},
        {"w-dcomm", 0, CLI_REAL, &fp.w_dcomm, "W", "descriptor commutativity's weight", .lo = 0, .hi = 1e6},
        {"wks-k", 0, CLI_INT, &wks_k, "K", "eigenpairs of the WKS (default: k)", .lo = 1, .hi = 1000},
        {"pairs", 0, CLI_STRING, &pairs_arg, "test|train", "train: 190 pairs among tr_reg_000-019, for tuning",
         .what = "test or train"},
        {"metric", 0, CLI_STRING, &metric_arg, "geodesic|euclidean", "euclidean: 3-D distance, for tuning",
         .what = "geodesic or euclidean"},
        {"max-pairs", 0, CLI_INT, &max_pairs, "N", "at most N pairs (default: all)", .lo = 1, .hi = 1 << 30},
        {"csv", 0, CLI_STRING, &csv, "PREFIX", "outputs PREFIX.<variant>.pairs.csv / .pck.csv", .what = "a path prefix"},
        {"quiet", 0, CLI_FLAG, &quiet_flag, NULL, "no per-pair lines", .what = NULL},
        {"faust", 0, CLI_STRING, &faust, "DIR", "the dataset (default $DFM_DATA/FAUST_r)", .what = "a dataset directory"},
        {"variants", 0, CLI_STRING, &variants, "O:S,...", "(w_orient, ZoomOut samples) configurations on the same pairs",
         .what = "O:S,..."},
        {"targets", 0, CLI_STRING, &targets_arg, "J0:J1", "only pairs whose target index is in [J0, J1] (shards)",
         .what = "J0:J1"},
    };
    int prc = bench_parse_options("axiomatic_faust", "[options]",
                                  "The axiomatic baseline of `dfm match` over the 190 FAUST_r test pairs.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    quiet = quiet_flag;
    if (strcmp(pairs_arg, "test") && strcmp(pairs_arg, "train"))
        return fprintf(stderr, "bench axiomatic_faust: --pairs needs test or train (got '%s')\n", pairs_arg), 2;
    if (strcmp(metric_arg, "geodesic") && strcmp(metric_arg, "euclidean"))
        return fprintf(stderr, "bench axiomatic_faust: --metric needs geodesic or euclidean (got '%s')\n", metric_arg), 2;
    train = !strcmp(pairs_arg, "train"), euclid = !strcmp(metric_arg, "euclidean");
    char tail;
    if (zoom_arg && (sscanf(zoom_arg, "%d:%d%c", &k0, &k1, &tail) != 2 || k0 < 0 || k1 < 0 || (k1 > 0 && k0 < 2) ||
                     (k1 > 0 && k1 < k0)))
        return fprintf(stderr, "bench axiomatic_faust: --zoomout needs K0:K1 with 2 <= K0 <= K1, or 0:0 (got '%s')\n",
                       zoom_arg), 2;
    if (targets_arg && (sscanf(targets_arg, "%d:%d%c", &j_lo, &j_hi, &tail) != 2 || j_lo < 0 || j_hi < j_lo))
        return fprintf(stderr, "bench axiomatic_faust: --targets needs J0:J1 with 0 <= J0 <= J1 (got '%s')\n", targets_arg), 2;
    Variant var[8];
    int nvar = 0;
    memset(var, 0, sizeof var);
    if (variants) {  // "ORIENT:SAMPLES,ORIENT:SAMPLES,..."
        const char *q = variants;
        while (*q && nvar < 8) {
            double o;
            int sm, used = 0;
            if (sscanf(q, "%lf:%d%n", &o, &sm, &used) != 2 || !(o >= 0) || sm < 0)
                return fprintf(stderr, "bench axiomatic_faust: --variants needs O:S,... (got '%s')\n", variants), 2;
            var[nvar].orient = o, var[nvar].samples = sm;
            snprintf(var[nvar].name, sizeof var[nvar].name, "o%g_s%d", o, sm);
            nvar++;
            q += used;
            if (*q == ',') q++;
        }
    } else {
        var[0].orient = fp.w_orient, var[0].samples = n_samples;
        snprintf(var[0].name, sizeof var[0].name, "o%g_s%d", fp.w_orient, n_samples);
        nvar = 1;
    }
    if (k0 < 0) k0 = k;
    int use_zo = k1 > 0;
    if (use_zo) k = k0;
    fp.k = k;
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = use_zo && k1 > k ? k1 : k;
    sp.wks_k = wks_k > 0 ? wks_k : k;
    sp.ops_k = k;  // per-mesh FM operators, reused by the 19 pairs of each shape
    if (sp.wks_k > sp.k_eig) sp.k_eig = sp.wks_k;
    ZoomOutParams zo = {.k_init = k, .k_final = k1, .step = step, .n_samples = n_samples, .brute_force = brute, .n_clusters = n_clusters};

    const char *data = getenv("DFM_DATA");
    if (!data || !*data) data = "../shared/data";
    char path[4200], dir[4096];
    if (faust) snprintf(dir, sizeof dir, "%s", faust);
    else snprintf(dir, sizeof dir, "%s/FAUST_r", data);
    snprintf(path, sizeof path, "%s/off/tr_reg_080.off", dir);
    FILE *probe = fopen(path, "r");
    if (!probe) {
        fprintf(stderr, "bench axiomatic_faust: %s not found (set DFM_DATA or --faust)\n", path);
        return 1;
    }
    fclose(probe);
    const int first = train ? 0 : 80;
    printf("axiomatic baseline on FAUST_r %s pairs: k=%d, WKS %d energies on %d eigenpairs (every %d-th kept), "
           "w_descr=%g w_lap=%g w_dcomm=%g w_orient=%g, ZoomOut %s %d:%d step %d samples %d, metric %s\n",
           train ? "train (000-019)" : "test (080-099)", k, sp.n_wks, sp.wks_k, sp.descr_step, fp.w_descr, fp.w_lap,
           fp.w_dcomm, fp.w_orient, use_zo ? "on" : "off", k, k1, step, n_samples, euclid ? "euclidean (tuning)" : "geodesic (heat)");

    DfmError err = {0};
    AxiomaticShape shapes[N_SHAPES];
    int *vts[N_SHAPES], nvts[N_SHAPES];
    double mesh_ms[N_SHAPES], mesh_cpu[N_SHAPES];
    if (n_shapes < 2 || n_shapes > N_SHAPES) return fprintf(stderr, "--shapes must be in [2, 20]\n"), 2;
    fp.zoomout_lstsq = zo_lstsq;
    for (int s = 0; s < n_shapes; s++) {
        snprintf(path, sizeof path, "%s/off/tr_reg_%03d.off", dir, first + s);
        double c0 = bench_cpu_ms();
        if (fmap_axiomatic_shape_load(&shapes[s], path, &sp, &err)) return fprintf(stderr, "%s\n", err.msg), 1;
        mesh_cpu[s] = bench_cpu_ms() - c0;
        mesh_ms[s] = shapes[s].ms_total;
        snprintf(path, sizeof path, "%s/corres/tr_reg_%03d.vts", dir, first + s);
        if (vts_read(path, shapes[s].ops.nv, &vts[s], &nvts[s], &err)) return fprintf(stderr, "%s\n", err.msg), 1;
    }
    double mesh_wall_sum = 0, mesh_cpu_sum = 0;
    for (int s = 0; s < n_shapes; s++) mesh_wall_sum += mesh_ms[s], mesh_cpu_sum += mesh_cpu[s];
    double mesh_med = bench_median(mesh_ms, n_shapes), mesh_cpu_med = bench_median(mesh_cpu, n_shapes);
    printf("per-mesh precompute (read, normalise, Laplacian, %d eigenpairs, WKS): median %.0f ms wall, %.0f ms CPU\n",
           sp.k_eig, mesh_med, mesh_cpu_med);

    if (j_lo < 1) j_lo = 1;
    if (j_hi > n_shapes - 1) j_hi = n_shapes - 1;
    int npairs_all = 0;
    for (int j = j_lo; j <= j_hi; j++) npairs_all += j;
    int npairs = npairs_all < max_pairs ? npairs_all : max_pairs;
    for (int v = 0; v < nvar; v++) {
        Variant *V = &var[v];
        V->fm = calloc((size_t)npairs, sizeof *V->fm), V->zo = calloc((size_t)npairs, sizeof *V->zo);
        V->fit = malloc(sizeof(double) * npairs), V->p2p = malloc(sizeof(double) * npairs);
        V->zoom = malloc(sizeof(double) * npairs), V->tot = malloc(sizeof(double) * npairs);
        V->cpu = malloc(sizeof(double) * npairs);
        V->efm = malloc(sizeof(double) * (size_t)npairs * 5000), V->ezo = malloc(sizeof(double) * (size_t)npairs * 5000);
        V->nfm = V->nzo = 0;
    }
    double *table_ms = malloc(sizeof(double) * N_SHAPES);
    int ip = 0, ntab = 0;
    // Pairs (i, j), i < j, grouped by target j so each target's geodesic table is built once.
    double floor_sum = 0, match_wall_ms = 0;
    for (int j = j_lo; j <= j_hi && ip < npairs; j++) {
        const AxiomaticShape *tg = &shapes[j];
        int *src = malloc(sizeof(int) * nvts[j]);
        int nsrc = distinct(src, vts[j], nvts[j], tg->ops.nv);
        FmapGeoTable tab;
        double t0 = dfm_now_ms();
        int rc = euclid ? euclid_table(&tab, &tg->mesh, src, nsrc, &err)
                        : fmap_geo_table_build(&tab, &tg->mesh, src, nsrc, &err);
        table_ms[ntab++] = dfm_now_ms() - t0;
        free(src);
        if (rc) return fprintf(stderr, "%s\n", err.msg), 1;
        // All pairs of this target: matched first (in parallel over sources with --threads T,
        // each pair single-threaded inside: OpenBLAS and the nested OpenMP loops run on one
        // thread in a parallel region), then evaluated serially.
        const int ni = j < npairs - ip ? j : npairs - ip;
        int **maps = calloc((size_t)ni * nvar * 2, sizeof(int *));  // [i][v][zo, fm] (V_src)
        char (*perr)[1100] = calloc((size_t)ni, sizeof *perr);
        double tw0 = dfm_now_ms();
#pragma omp parallel for schedule(dynamic, 1) num_threads(pair_threads) if (pair_threads > 1)
        for (int i = 0; i < ni; i++) {
            const AxiomaticShape *sr = &shapes[i];
            for (int v = 0; v < nvar && !perr[i][0]; v++) {
                Variant *V = &var[v];
                AxiomaticParams fpv = fp;
                fpv.w_orient = V->orient;
                ZoomOutParams zov = zo;
                zov.n_samples = V->samples;
                AxiomaticTimes tm;
                int *p2p = malloc(sizeof(int) * sr->ops.nv), *p2p_fm = malloc(sizeof(int) * sr->ops.nv);
                maps[((size_t)i * nvar + v) * 2] = p2p, maps[((size_t)i * nvar + v) * 2 + 1] = p2p_fm;
                DfmError e = {0};
                double ta = dfm_now_ms(), ca = pair_threads > 1 ? thread_cpu_ms() : bench_cpu_ms();
                if (!p2p || !p2p_fm) {
                    snprintf(perr[i], sizeof perr[i], "out of memory");
                } else if (fmap_axiomatic_match(p2p, p2p_fm, sr, tg, &fpv, use_zo ? &zov : NULL, &tm, &e)) {
                    snprintf(perr[i], sizeof perr[i], "%s", e.msg);
                } else {
                    V->tot[ip + i] = dfm_now_ms() - ta;
                    V->cpu[ip + i] = (pair_threads > 1 ? thread_cpu_ms() : bench_cpu_ms()) - ca;
                    V->fit[ip + i] = tm.fit_ms, V->p2p[ip + i] = tm.p2p_ms, V->zoom[ip + i] = tm.zoomout_ms;
                }
            }
        }
        match_wall_ms += dfm_now_ms() - tw0;
        for (int i = 0; i < ni; i++, ip++) {
            if (perr[i][0]) return fprintf(stderr, "pair %d-%d: %s\n", first + i, first + j, perr[i]), 1;
            const AxiomaticShape *sr = &shapes[i];
            int n = nvts[i] < nvts[j] ? nvts[i] : nvts[j];
            if (!quiet) printf("  tr_reg_%03d -> tr_reg_%03d", first + i, first + j);
            for (int v = 0; v < nvar; v++) {
                Variant *V = &var[v];
                const int *p2p = maps[((size_t)i * nvar + v) * 2], *p2p_fm = maps[((size_t)i * nvar + v) * 2 + 1];
                FmapPairResult *ra = &V->fm[ip], *rb = &V->zo[ip];
                snprintf(ra->src, sizeof ra->src, "tr_reg_%03d", first + i);
                snprintf(ra->tgt, sizeof ra->tgt, "tr_reg_%03d", first + j);
                *rb = *ra;
                ra->seconds = (V->fit[ip] + V->p2p[ip]) / 1000.0;
                rb->seconds = V->tot[ip] / 1000.0;
                if (fmap_eval_pair(V->efm + V->nfm, &ra->err_x100, p2p_fm, sr->ops.nv, vts[i], vts[j], n, &tab, &err) ||
                    fmap_eval_pair(V->ezo + V->nzo, &rb->err_x100, p2p, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                    return fprintf(stderr, "%s\n", err.msg), 1;
                V->nfm += n, V->nzo += n;
                if (!quiet)
                    printf("  | %s: fm %6.2f zo %6.2f (%4.0f ms cpu)", V->name, ra->err_x100, rb->err_x100, V->cpu[ip]);
            }
            if (!quiet) printf("\n");
            fflush(stdout);
            int *gt = malloc(sizeof(int) * sr->ops.nv);
            double e_gt = 0;
            if (fmap_gt_pointmap(gt, sr->ops.nv, vts[i], vts[j], n, tg->ops.nv, &err) ||
                fmap_eval_pair(NULL, &e_gt, gt, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                return fprintf(stderr, "%s\n", err.msg), 1;
            floor_sum += e_gt;
            free(gt);
        }
        for (size_t q = 0; q < (size_t)ni * nvar * 2; q++) free(maps[q]);
        free(maps), free(perr);
        fmap_geo_table_free(&tab);
    }
    double med_tab = bench_median(table_ms, ntab);
    printf("\nground-truth vertex map (the floor): mean %.3f over %d pairs; geodesic table per target: median %.0f ms\n",
           floor_sum / npairs, npairs, med_tab);
    double thr[N_PCK], pck[N_PCK];
    fmap_pck_thresholds(thr, N_PCK, 0.25);
    char line[2048];
    size_t ll = 0;
    ll += (size_t)snprintf(line + ll, sizeof line - ll, "bench axiomatic_faust: pairs=%d mesh_ms=%.0f mesh_cpu_ms=%.0f", npairs,
                           mesh_med, mesh_cpu_med);
    for (int v = 0; v < nvar; v++) {
        Variant *V = &var[v];
        FmapEvalSummary s_fm, s_zo;
        fmap_eval_summarize(&s_fm, V->fm, npairs);
        fmap_eval_summarize(&s_zo, V->zo, npairs);
        char title[256];
        printf("\n== variant %s (w_orient %g, ZoomOut samples %d)\n", V->name, V->orient, V->samples);
        fmap_pck(pck, V->efm, V->nfm, thr, N_PCK);
        snprintf(title, sizeof title, "functional map + point map (before ZoomOut)");
        fmap_eval_print_table(stdout, title, &s_fm, thr, pck, N_PCK);
        if (use_zo) {
            fmap_pck(pck, V->ezo, V->nzo, thr, N_PCK);
            fmap_eval_print_table(stdout, "after ZoomOut", &s_zo, thr, pck, N_PCK);
        }
        int flips = 0;  // pairs whose final error is dominated by a left-right flip (> 10 x100)
        for (int q = 0; q < npairs; q++) flips += (use_zo ? V->zo : V->fm)[q].err_x100 > 10.0;
        double sum_cpu = 0;
        for (int q = 0; q < npairs; q++) sum_cpu += V->cpu[q];
        double m_fit = bench_median(V->fit, npairs), m_p2p = bench_median(V->p2p, npairs), m_zo = bench_median(V->zoom, npairs),
               m_tot = bench_median(V->tot, npairs), m_cpu = bench_median(V->cpu, npairs);
        // pyFM's protocol (issue 5): per pair fit + ZoomOut, plus the per-mesh cost amortised
        // over the pairs; the whole job is npairs x 4000 + n_shapes x 350 ms for pyFM.
        const double amort = (double)n_shapes / npairs;
        const double our_cpu = sum_cpu / npairs + mesh_cpu_sum / n_shapes * amort;
        const double ratio_cpu = (PYFM_PAIR_MS + PYFM_MESH_MS * amort) / our_cpu;
        printf("  pairs with error > 10 (flips): %d of %d\n", flips, npairs);
        printf("  per pair, median wall: total %.1f ms = fit %.1f + point map %.1f + ZoomOut %.1f; median CPU %.1f ms\n",
               m_tot, m_fit, m_p2p, m_zo, m_cpu);
        printf("  per pair with the per-mesh cost amortised (%d meshes / %d pairs), CPU: %.1f ms (mean pair %.1f + "
               "mesh %.1f)\n", n_shapes, npairs, our_cpu, sum_cpu / npairs, mesh_cpu_sum / n_shapes * amort);
        printf("  vs pyFM (%.1f mean, %.1f median, %.0f ms per pair + %.0f ms per mesh, measured on this machine, issue 5):"
               " %.1fx faster (CPU, amortised as above)\n", PYFM_MEAN, PYFM_MEDIAN, PYFM_PAIR_MS, PYFM_MESH_MS, ratio_cpu);
        ll += (size_t)snprintf(line + ll, sizeof line - ll,
                               " %s_mean_fm=%.3f %s_mean_zo=%.3f %s_median_zo=%.3f %s_pair_ms=%.1f %s_pair_cpu_ms=%.1f"
                               " %s_amortised_cpu_ms=%.1f %s_pyfm_ratio_cpu=%.1f",
                               V->name, s_fm.mean_x100, V->name, use_zo ? s_zo.mean_x100 : NAN, V->name,
                               use_zo ? s_zo.median_x100 : s_fm.median_x100, V->name, m_tot, V->name, m_cpu,
                               V->name, our_cpu, V->name, ratio_cpu);
        char path_v[4200], def_csv[2048];
        if (!csv) {
            // bench/run runs from the repository root: keep outputs in the ignored build/ dir.
            FILE *t = fopen("build/.axiomatic_probe", "w");
            if (t) fclose(t), remove("build/.axiomatic_probe");
            snprintf(def_csv, sizeof def_csv, "%s", t ? "build/axiomatic_faust" : "axiomatic_faust");
        } else {
            snprintf(def_csv, sizeof def_csv, "%s", csv);
        }
        snprintf(path_v, sizeof path_v, "%s.%s.pairs.csv", def_csv, V->name);
        if (fmap_eval_write_pairs_csv(path_v, use_zo ? V->zo : V->fm, npairs, &err)) fprintf(stderr, "%s\n", err.msg);
        else printf("  per-pair results: %s\n", path_v);
        fmap_pck(pck, use_zo ? V->ezo : V->efm, use_zo ? V->nzo : V->nfm, thr, N_PCK);
        snprintf(path_v, sizeof path_v, "%s.%s.pck.csv", def_csv, V->name);
        if (fmap_eval_write_pck_csv(path_v, thr, pck, N_PCK, &err)) fprintf(stderr, "%s\n", err.msg);
        else printf("  PCK curve: %s\n", path_v);
        free(V->fm), free(V->zo), free(V->fit), free(V->p2p), free(V->zoom), free(V->tot), free(V->cpu);
        free(V->efm), free(V->ezo);
    }
    // Wall clock of the whole job with --threads T: every mesh (serial, BLAS on T threads)
    // plus every match (pairs in parallel); all variants together.
    const double amort = (double)n_shapes / npairs;
    const double wall_pair = match_wall_ms / npairs + mesh_wall_sum / n_shapes * amort;
    const double ratio_wall = nvar * (PYFM_PAIR_MS + PYFM_MESH_MS * amort) / wall_pair;
    printf("\nwall clock, %d thread%s (pairs in parallel when > 1, single-threaded each), %d variant%s: matches %.1f s + meshes "
           "%.1f s = %.1f ms per pair amortised; vs pyFM %.1fx%s\n",
           pair_threads, pair_threads > 1 ? "s" : "", nvar, nvar > 1 ? "s" : "", match_wall_ms / 1e3, mesh_wall_sum / 1e3,
           wall_pair, ratio_wall, nvar > 1 ? " (all variants)" : "");
    ll += (size_t)snprintf(line + ll, sizeof line - ll, " threads=%d pair_wall_ms=%.1f pyfm_ratio_wall=%.1f", pair_threads,
                           wall_pair / nvar, ratio_wall);
    printf("%s\n", line);
    free(table_ms);
    for (int s = 0; s < n_shapes; s++) fmap_axiomatic_shape_free(&shapes[s]), free(vts[s]);
    return 0;
}
