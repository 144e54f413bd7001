// bench/run mwp [options]: MWP (multiscale spectral manifold wavelet preservation, mwp.h)
// beside the present axiomatic functional map (axiomatic.h, as `dfm match`), on all test
// pairs i < j of FAUST_r (190) and SMAL_r (136), mapped i → j and evaluated on j with the
// field's protocol (mean geodesic error ×100, heat-method geodesics on the target divided by
// √area, over the ground-truth points), with the time per pair.
//
// Per pair: the axiomatic fit (k = 35, WKS, descriptor preservation + Laplacian and descriptor
// commutativity + orientation, the defaults of `dfm match`) and its point map = "fm"; then
// each MWP variant refines that same point map ("mwp_<k>_<nf>_<iters>"); optionally ZoomOut
// from the fitted map ("zo", --zoomout K0:K1) as the usual refinement for comparison.
// Time per pair: fm = fit + point map; a variant = fm + its refinement (precompute per mesh
// excluded, printed separately). CPU time of the process (run with OMP_NUM_THREADS=1 for the
// one-core figure; wall time is printed too).
//
// Options: --dataset faust|smal|both (both) --split test|val (test; val = the last 10 FAUST_r /
//          last 6 SMAL_r training shapes, for choosing MWP's parameters)
//          --variants "K:NF:IT,..." (default "100:5:10") --zoomout K0:K1 (off) --max-pairs N
//          --quiet
// Last line: "bench mwp: <dataset>_pairs=… <dataset>_fm_mean=… <dataset>_fm_pair_ms=…
//             <dataset>_<variant>_mean=… _median=… _pair_ms=… [<dataset>_zo_mean=… _pair_ms=…] …".
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"
#include "core/error.h"
#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/eval.h"
#include "fmap/mwp.h"
#include "geom/vts_io.h"

#define MAX_SHAPES 32
#define MAX_VARIANTS 8

static double cpu_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(const double *v, int n) {
    double *c = malloc(sizeof(double) * (size_t)n);
    memcpy(c, v, sizeof(double) * (size_t)n);
    qsort(c, (size_t)n, sizeof(double), cmp_d);
    double m = n % 2 ? c[n / 2] : 0.5 * (c[n / 2 - 1] + c[n / 2]);
    free(c);
    return m;
}

static double mean(const double *v, int n) {
    double s = 0;
    for (int i = 0; i < n; i++) s += v[i];
    return n ? s / n : NAN;
}

typedef struct Variant {
    char name[48];
    MwpParams p;
    double *err, *ms, *cpu;  // (pairs)
    int *iters;
} Variant;

// One dataset: returns the number of pairs evaluated (0 on error) and appends its keys to line.
static int run_dataset(const char *data, const char *set, int val, Variant *var, int nvar, int k0, int k1,
                       int max_pairs, int quiet, char *line, size_t line_cap) {
    char path[4096], names[MAX_SHAPES][BENCH_NAME_LEN];
    snprintf(path, sizeof path, "%s/%s/%s", data, set, val ? "train.txt" : "test.txt");
    int ns = bench_read_names(names, MAX_SHAPES, path, val ? (!strcmp(set, "FAUST_r") ? 10 : 6) : 0);
    if (ns < 2) {
        fprintf(stderr, "bench mwp: cannot read the shape list %s\n", path);
        return 0;
    }
    AxiomaticParams fp = fmap_axiomatic_defaults();
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = k1 > fp.k ? k1 : fp.k;
    for (int v = 0; v < nvar; v++)
        if (var[v].p.k > sp.k_eig) sp.k_eig = var[v].p.k;
    sp.wks_k = fp.k;
    sp.ops_k = fp.k;
    DfmError err = {0};
    AxiomaticShape *sh = calloc((size_t)ns, sizeof *sh);
    int *vts[MAX_SHAPES], nvts[MAX_SHAPES];
    double mesh_ms = 0;
    for (int s = 0; s < ns; s++) {
        if (snprintf(path, sizeof path, "%s/%s/off/%s.off", data, set, names[s]) >= (int)sizeof path)
            return fprintf(stderr, "bench mwp: %s: path too long\n", names[s]), 0;
        if (fmap_axiomatic_shape_load(&sh[s], path, &sp, &err)) return fprintf(stderr, "%s\n", err.msg), 0;
        mesh_ms += sh[s].ms_total;
        if (snprintf(path, sizeof path, "%s/%s/corres/%s.vts", data, set, names[s]) >= (int)sizeof path)
            return fprintf(stderr, "bench mwp: %s: path too long\n", names[s]), 0;
        if (vts_read(path, sh[s].ops.nv, &vts[s], &nvts[s], &err)) return fprintf(stderr, "%s\n", err.msg), 0;
    }
    int npairs = ns * (ns - 1) / 2;
    if (npairs > max_pairs) npairs = max_pairs;
    printf("%s %s: %d shapes, %d pairs; per mesh %.0f ms (read, %d eigenpairs, WKS, FM operators); fm = axiomatic k=%d "
           "(orient %g)\n", set, val ? "validation (end of train.txt)" : "test", ns, npairs, mesh_ms / ns, sp.k_eig,
           fp.k, fp.w_orient);
    double *e_fm = malloc(sizeof(double) * npairs), *ms_fm = malloc(sizeof(double) * npairs),
           *cpu_fm = malloc(sizeof(double) * npairs), *e_zo = malloc(sizeof(double) * npairs),
           *cpu_zo = malloc(sizeof(double) * npairs), *e_floor = malloc(sizeof(double) * npairs);
    for (int v = 0; v < nvar; v++) {
        var[v].err = malloc(sizeof(double) * npairs), var[v].ms = malloc(sizeof(double) * npairs);
        var[v].cpu = malloc(sizeof(double) * npairs), var[v].iters = malloc(sizeof(int) * npairs);
    }
    ZoomOutParams zo = {.k_init = fp.k, .k_final = k1, .step = 5, .n_samples = 0};
    int ip = 0;
    for (int j = 1; j < ns && ip < npairs; j++) {
        AxiomaticShape *tg = &sh[j];
        FmapGeoTable tab;
        if (fmap_geo_table_build(&tab, &tg->mesh, vts[j], nvts[j], &err)) return fprintf(stderr, "%s\n", err.msg), 0;
        for (int i = 0; i < j && ip < npairs; i++, ip++) {
            AxiomaticShape *sr = &sh[i];
            int n = nvts[i] < nvts[j] ? nvts[i] : nvts[j];
            int *p_fm = malloc(sizeof(int) * sr->ops.nv), *p = malloc(sizeof(int) * sr->ops.nv);
            double w0 = dfm_now_ms(), c0 = cpu_ms();
            AxiomaticTimes tm;
            if (fmap_axiomatic_match(p_fm, NULL, sr, tg, &fp, NULL, &tm, &err)) return fprintf(stderr, "%s\n", err.msg), 0;
            ms_fm[ip] = dfm_now_ms() - w0, cpu_fm[ip] = cpu_ms() - c0;
            if (fmap_eval_pair(NULL, &e_fm[ip], p_fm, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                return fprintf(stderr, "%s\n", err.msg), 0;
            if (!quiet) printf("  %s -> %s | fm %6.2f (%4.0f ms)", names[i], names[j], e_fm[ip], cpu_fm[ip]);
            FmapBasis bx = fmap_axiomatic_basis(tg), by = fmap_axiomatic_basis(sr);
            for (int v = 0; v < nvar; v++) {
                MwpParams mp = var[v].p;
                mp.clusters_x = tg->clusters.n == tg->ops.nv ? &tg->clusters : NULL;
                double w1 = dfm_now_ms(), c1 = cpu_ms();
                if (fmap_mwp_refine(NULL, p, p_fm, &bx, &by, &mp, &var[v].iters[ip], &err))
                    return fprintf(stderr, "%s\n", err.msg), 0;
                var[v].ms[ip] = ms_fm[ip] + dfm_now_ms() - w1, var[v].cpu[ip] = cpu_fm[ip] + cpu_ms() - c1;
                if (fmap_eval_pair(NULL, &var[v].err[ip], p, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                    return fprintf(stderr, "%s\n", err.msg), 0;
                if (!quiet)
                    printf(" | %s %6.2f (%4.0f ms, %d it)", var[v].name, var[v].err[ip], var[v].cpu[ip], var[v].iters[ip]);
            }
            if (k1 > 0) {
                double c2 = cpu_ms();
                if (fmap_axiomatic_match(p, NULL, sr, tg, &fp, &zo, &tm, &err)) return fprintf(stderr, "%s\n", err.msg), 0;
                cpu_zo[ip] = cpu_ms() - c2;
                if (fmap_eval_pair(NULL, &e_zo[ip], p, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                    return fprintf(stderr, "%s\n", err.msg), 0;
                if (!quiet) printf(" | zo %6.2f (%4.0f ms)", e_zo[ip], cpu_zo[ip]);
            }
            if (fmap_gt_pointmap(p, sr->ops.nv, vts[i], vts[j], n, tg->ops.nv, &err) ||
                fmap_eval_pair(NULL, &e_floor[ip], p, sr->ops.nv, vts[i], vts[j], n, &tab, &err))
                return fprintf(stderr, "%s\n", err.msg), 0;
            if (!quiet) printf("\n");
            fflush(stdout);
            free(p_fm), free(p);
        }
        fmap_geo_table_free(&tab);
    }
    const char *tag = !strcmp(set, "FAUST_r") ? "faust" : "smal";
    size_t ll = strlen(line);
    printf("%s: ground-truth vertex map (the floor) %.3f\n", set, mean(e_floor, ip));
    printf("%s: fm (axiomatic, no refinement)   mean %.3f median %.3f | CPU per pair %.0f ms (median), wall %.0f ms\n", set,
           mean(e_fm, ip), median(e_fm, ip), median(cpu_fm, ip), median(ms_fm, ip));
    ll += (size_t)snprintf(line + ll, line_cap - ll, " %s_pairs=%d %s_fm_mean=%.3f %s_fm_pair_ms=%.0f", tag, ip, tag,
                           mean(e_fm, ip), tag, median(cpu_fm, ip));
    for (int v = 0; v < nvar; v++) {
        double it = 0;
        for (int q = 0; q < ip; q++) it += var[v].iters[q];
        printf("%s: %-18s mean %.3f median %.3f | CPU per pair %.0f ms (median; fm included), wall %.0f ms; %.1f "
               "iterations on average\n", set, var[v].name, mean(var[v].err, ip), median(var[v].err, ip),
               median(var[v].cpu, ip), median(var[v].ms, ip), it / ip);
        ll += (size_t)snprintf(line + ll, line_cap - ll, " %s_%s_mean=%.3f %s_%s_median=%.3f %s_%s_pair_ms=%.0f", tag,
                               var[v].name, mean(var[v].err, ip), tag, var[v].name, median(var[v].err, ip), tag,
                               var[v].name, median(var[v].cpu, ip));
        free(var[v].err), free(var[v].ms), free(var[v].cpu), free(var[v].iters);
    }
    if (k1 > 0) {
        printf("%s: zo (ZoomOut %d:%d)           mean %.3f median %.3f | CPU per pair %.0f ms (median; fit included)\n", set,
               k0, k1, mean(e_zo, ip), median(e_zo, ip), median(cpu_zo, ip));
        ll += (size_t)snprintf(line + ll, line_cap - ll, " %s_zo_mean=%.3f %s_zo_pair_ms=%.0f", tag, mean(e_zo, ip), tag,
                               median(cpu_zo, ip));
    }
    free(e_fm), free(ms_fm), free(cpu_fm), free(e_zo), free(cpu_zo), free(e_floor);
    for (int s = 0; s < ns; s++) fmap_axiomatic_shape_free(&sh[s]), free(vts[s]);
    free(sh);
    return ip;
}

static int dataset_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;  // cli_parse's message: "--dataset needs faust, smal or both (got 'VALUE')"
    if (strcmp(value, "faust") && strcmp(value, "smal") && strcmp(value, "both")) return -1;
    *(const char **)o->target = value;
    return 0;
}

int main(int argc, char **argv) {
    const char *dataset = "both", *variants = "100:5:10";
    int k0 = 0, k1 = 0, max_pairs = 1 << 30;
    bool val = false, quiet = false;
    CliKRange zoom = {0};
    const CliOption options[] = {
        {"dataset", 0, CLI_CALL, &dataset, "NAME", "faust, smal or both (default both)", .call = dataset_option,
         .what = "faust, smal or both"},
        {"split", 0, CLI_CALL, &val, "SPLIT",
         "test (default), or val: the last 10 FAUST_r / last 6 SMAL_r training shapes, for choosing MWP's parameters",
         .call = bench_split_option, .what = "test or val"},
        {"variants", 0, CLI_STRING, &variants, "K:NF:IT,...", "the MWP variants (default 100:5:10)", .what = "K:NF:IT,..."},
        {"zoomout", 0, CLI_KRANGE, &zoom, "35:K1", "also ZoomOut from the k = 35 fit to K1 (default: off)", .what = NULL},
        {"max-pairs", 0, CLI_INT, &max_pairs, "N", "at most N pairs per dataset (default: all)", .lo = 1, .hi = 1 << 30},
        {"quiet", 0, CLI_FLAG, &quiet, NULL, "no per-pair lines", .what = NULL},
    };
    int prc = bench_parse_options("mwp", "[--dataset faust|smal|both] [--split test|val] [--variants K:NF:IT,...] "
                                  "[--zoomout 35:K1] [--max-pairs N] [--quiet]",
                                  "MWP refinement beside the axiomatic functional map on FAUST_r and SMAL_r test pairs.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    if (zoom.given && !zoom.none) {
        if (zoom.k0 != 35 || zoom.k1 <= zoom.k0)
            return fprintf(stderr, "bench mwp: --zoomout 35:K1 with K1 > 35 (ZoomOut starts from the k = 35 fit)\n"), 2;
        k0 = zoom.k0, k1 = zoom.k1;
    }
    Variant var[MAX_VARIANTS];
    int nvar = 0;
    for (const char *q = variants; *q && nvar < MAX_VARIANTS;) {
        int k, nf, it, used = 0;
        if (sscanf(q, "%d:%d:%d%n", &k, &nf, &it, &used) != 3 || k < 2 || nf < 1 || it < 0)
            return fprintf(stderr, "bench mwp: --variants needs K:NF:IT,... (got '%s')\n", variants), 2;
        var[nvar].p = fmap_mwp_defaults();
        var[nvar].p.k = k, var[nvar].p.n_scales = nf, var[nvar].p.iters = it;
        snprintf(var[nvar].name, sizeof var[nvar].name, "mwp_%d_%d_%d", k, nf, it);
        nvar++;
        q += used;
        if (*q == ',') q++;
    }
    const char *data = getenv("DFM_DATA");
    if (!data || !*data) data = "../shared/data";
    char line[4096];
    snprintf(line, sizeof line, "bench mwp:");
    int any = 0;
    if (!strcmp(dataset, "faust") || !strcmp(dataset, "both"))
        any += run_dataset(data, "FAUST_r", val, var, nvar, k0, k1, max_pairs, quiet, line, sizeof line) > 0;
    if (!strcmp(dataset, "smal") || !strcmp(dataset, "both"))
        any += run_dataset(data, "SMAL_r", val, var, nvar, k0, k1, max_pairs, quiet, line, sizeof line) > 0;
    if (!any) return fprintf(stderr, "bench mwp: no dataset ran (set DFM_DATA; --dataset faust|smal|both)\n"), 1;
    printf("paper (seed 004, Tables 1-3), MWP: FAUST_r -> FAUST_a 6.8, TOSCA_r 3.0, SMAL_r 18\n");
    printf("%s\n", line);
    return 0;
}
