// bench/run operators [--mesh tr_reg_080] [--k 128] [--runs 7] [--scipy-runs 5] [--tol 1e-10]
//                     [--method auto|arpack|bands] [--no-scipy]
//
// The full operator precompute of one FAUST_r mesh on one core (OpenMP and OpenBLAS set to one
// thread): read (mesh_read), normalise (mesh_normalize), then geom_operators_build_timed: cotan
// L + lumped M, K eigenpairs, normals + tangent frames + gradX/gradY; the median of --runs runs
// per stage. Then geom_eigs_ex alone (--method) with its statistics, and one plain ARPACK run. In the same run, the comparator: scipy's
// eigsh (Debian's /usr/bin/python3, one thread) on the very same L and M, same K, same shift
// and tolerance, timing only the eigsh call inside Python (bench/operators_scipy.py), median
// of --scipy-runs. Also prints the largest relative difference between the two spectra.
// Last line: "bench operators: total_ms=… eigs_ms=… scipy_eigsh_ms=… speedup=…" with
// speedup = scipy_eigsh_ms / eigs_ms.
#include <cblas.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "bench_util.h"
#include "core/error.h"
#include "core/npy.h"
#include "core/timer.h"
#include "geom/eigen.h"
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/operators.h"
#include "bench/bench_util.h"

enum { ST_READ, ST_NORM, ST_LAP, ST_EIGS, ST_GRAD, ST_TOTAL, ST_N };
static const char *stage_name[ST_N] = {"read", "normalise", "L + M", "eigs", "frames + grad", "total"};


// Process CPU time: less sensitive than wall time to other jobs on a shared machine.
static double cpu_now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int die(const DfmError *err) {
    fprintf(stderr, "bench operators: %s\n", err->msg);
    return 1;
}

static int write_col(const char *dir, const char *name, const double *x, int64_t n, DfmError *err) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return npy_write_f64(path, x, n, 1, err);
}

static int eigs_method_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    if (strcmp(value, "auto") && strcmp(value, "arpack") && strcmp(value, "bands")) return -1;
    *(const char **)o->target = value;
    return 0;
}

int main(int argc, char **argv) {
    const char *mesh_name = "tr_reg_080", *method_name = "auto";
    int k = 128, runs = 7, scipy_runs = 5, use_scipy = 1;
    double tol = 1e-10;
    bool no_scipy = false;
    const CliOption options[] = {
        {"mesh", 0, CLI_STRING, &mesh_name, "NAME", "the FAUST_r mesh (default tr_reg_080)", .what = "a mesh name"},
        {"k", 0, CLI_INT, &k, "K", "eigenpairs (default 128)", .lo = 1, .hi = 1024},
        {"runs", 0, CLI_INT, &runs, "R", "the median of R runs (default 7)", .lo = 1, .hi = 1000},
        {"scipy-runs", 0, CLI_INT, &scipy_runs, "R", "runs of the SciPy comparator (default 5)", .lo = 1, .hi = 1000},
        {"tol", 0, CLI_REAL, &tol, "TOL", "the eigensolver's tolerance (default 1e-10)", .lo = 0, .hi = 1, .open = true},
        {"method", 0, CLI_CALL, &method_name, "M", "the eigensolver: auto (default), arpack or bands",
         .call = eigs_method_option, .what = "auto, arpack or bands"},
        {"no-scipy", 0, CLI_FLAG, &no_scipy, NULL, "skip the SciPy comparator", .what = NULL},
    };
    int prc = bench_parse_options("operators", "[--mesh NAME] [--k K] [--runs R] [--scipy-runs R] [--tol TOL] [--method M] [--no-scipy]",
                                  "The operators of one FAUST_r mesh (eigenbasis, gradients), against SciPy's.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    use_scipy = !no_scipy;
    GeomEigsOptions eopt;
    geom_eigs_default_options(&eopt);
    if (!strcmp(method_name, "arpack")) eopt.method = GEOM_EIGS_ARPACK;
    else if (!strcmp(method_name, "bands")) eopt.method = GEOM_EIGS_BANDS;
    omp_set_num_threads(1);
    openblas_set_num_threads(1);

    const char *data = getenv("DFM_DATA");
    if (!data || !*data) data = "../shared/data";
    char path[4096];
    snprintf(path, sizeof path, "%s/FAUST_r/off/%s.off", data, mesh_name);

    double *t[ST_N];
    for (int s = 0; s < ST_N; s++) t[s] = calloc((size_t)runs, sizeof(double));
    double *cpu_total = calloc((size_t)runs, sizeof(double)), *cpu_eigs = calloc((size_t)runs, sizeof(double));
    DfmError err = {0};
    Mesh m = {0};
    Operators ops = {0};
    for (int r = 0; r < runs; r++) {
        mesh_free(&m);
        geom_operators_free(&ops);
        double t0 = dfm_now_ms(), c0 = cpu_now_ms();
        if (mesh_read(path, &m, &err)) return die(&err);
        double t1 = dfm_now_ms();
        if (mesh_normalize(&m, NULL, &err)) return die(&err);
        double t2 = dfm_now_ms();
        OperatorsTimings ot;
        if (geom_operators_build_timed(&m, k, &ops, &ot, &err)) return die(&err);
        double t3 = dfm_now_ms();
        cpu_total[r] = cpu_now_ms() - c0;
        t[ST_READ][r] = t1 - t0;
        t[ST_NORM][r] = t2 - t1;
        t[ST_LAP][r] = ot.ms_laplacian;
        t[ST_EIGS][r] = ot.ms_eigs;
        t[ST_GRAD][r] = ot.ms_frames + ot.ms_grad;
        t[ST_TOTAL][r] = t3 - t0;
    }
    double med[ST_N];
    printf("operators precompute of %s (V = %d, F = %d), K = %d, 1 thread, median of %d runs "
           "(geom_operators_build_timed)\n",
           mesh_name, m.nv, m.nf, k, runs);
    for (int s = 0; s < ST_N; s++) {
        med[s] = bench_median(t[s], runs);
        printf("  %-14s %9.2f ms\n", stage_name[s], med[s]);
    }
    const SparseD L = ops.L;
    const double *mass = ops.mass, *evals = ops.evals;
    // The eigensolver alone, with statistics, for the chosen method (default: what geom_eigs does)
    // and, as an in-run comparator, one plain ARPACK run (no bands).
    double *ev2 = malloc(sizeof(double) * (size_t)k), *vec2 = malloc(sizeof(double) * (size_t)k * (size_t)m.nv);
    GeomEigsStats st = {0};
    double *tm = calloc((size_t)runs, sizeof(double));
    for (int r = 0; r < runs; r++) {
        double c0 = cpu_now_ms();
        if (geom_eigs_ex(&L, mass, k, tol, &eopt, ev2, vec2, &st, &err)) return die(&err);
        cpu_eigs[r] = cpu_now_ms() - c0;
        tm[r] = st.ms_total;
    }
    printf("  process CPU time (median): whole precompute %.2f ms, geom_eigs_ex alone %.2f ms\n",
           bench_median(cpu_total, runs), bench_median(cpu_eigs, runs));
    printf("  geom_eigs_ex (%s, tol %g): median %.2f ms; last run: %d band(s), %d factorisations %.2f ms, %d solves "
           "%.2f ms, ARPACK %.2f ms, merge %.2f ms, %d repair(s)%s\n",
           method_name, tol, bench_median(tm, runs), st.n_bands, st.n_factor, st.ms_factor, st.n_solves, st.ms_solve,
           st.ms_arpack, st.ms_merge, st.n_repairs, st.fell_back ? ", fell back to one run" : "");
    GeomEigsOptions one;
    geom_eigs_default_options(&one);
    one.method = GEOM_EIGS_ARPACK;
    int runs1 = runs < 3 ? runs : 3;
    for (int r = 0; r < runs1; r++) {
        if (geom_eigs_ex(&L, mass, k, tol, &one, ev2, vec2, &st, &err)) return die(&err);
        tm[r] = st.ms_total;
    }
    printf("  one ARPACK run (ncv = 2K+1, no bands): median %.2f ms of %d (%d solves %.2f ms, ARPACK %.2f ms)\n",
           bench_median(tm, runs1), runs1, st.n_solves, st.ms_solve, st.ms_arpack);
    free(tm);
    free(cpu_total);
    free(cpu_eigs);
    free(ev2);
    free(vec2);
    const double sigma = geom_eigs_default_sigma(&L, mass);

    double scipy_ms = NAN, maxrel = NAN;
    if (use_scipy) {
        char dir[] = "/tmp/dfm_bench_operators_XXXXXX";
        if (!mkdtemp(dir)) {
            perror("mkdtemp");
            return 1;
        }
        double *rp = malloc(sizeof(double) * ((size_t)m.nv + 1)), *ci = malloc(sizeof(double) * (size_t)L.nnz);
        for (int i = 0; i <= m.nv; i++) rp[i] = L.rowptr[i];
        for (int p = 0; p < L.nnz; p++) ci[p] = L.colind[p];
        if (write_col(dir, "rowptr.npy", rp, m.nv + 1, &err) || write_col(dir, "colind.npy", ci, L.nnz, &err) ||
            write_col(dir, "val.npy", L.val, L.nnz, &err) || write_col(dir, "mass.npy", mass, m.nv, &err))
            return die(&err);
        free(rp);
        free(ci);
        const char *src = getenv("DFM_SOURCE_DIR");
        char cmd[8192];
        snprintf(cmd, sizeof cmd,
                 "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 /usr/bin/python3 %s/bench/operators_scipy.py "
                 "%s %d %.17g %.17g %d",
                 src && *src ? src : ".", dir, k, sigma, tol, scipy_runs);
        FILE *p = popen(cmd, "r");
        char line[512];
        while (p && fgets(line, sizeof line, p)) {
            char *q = strstr(line, "scipy_eigsh_ms=");
            if (q) scipy_ms = atof(q + strlen("scipy_eigsh_ms="));
            fputs("  scipy: ", stdout);
            fputs(line, stdout);
        }
        if (p) pclose(p);
        snprintf(path, sizeof path, "%s/scipy_evals.npy", dir);
        double *se = NULL;
        int64_t rows = 0, cols = 0;
        int ndim = 0, was_f32 = 0;
        if (npy_read(path, &se, &rows, &cols, &ndim, &was_f32, &err) == 0 && rows * (cols ? cols : 1) >= k) {
            maxrel = 0;
            for (int j = 1; j < k; j++) maxrel = fmax(maxrel, fabs(se[j] - evals[j]) / fabs(se[j]));
            printf("  spectra agree: max relative difference over lambda_1..lambda_%d = %.3e\n", k - 1, maxrel);
        } else {
            printf("  could not read scipy's eigenvalues: %s\n", err.msg);
        }
        free(se);
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
        if (system(cmd) != 0) fprintf(stderr, "bench operators: could not remove %s\n", dir);
    }
    printf("  eigs vs scipy eigsh: %.2fx faster\n", scipy_ms / med[ST_EIGS]);
    printf("bench operators: total_ms=%.2f eigs_ms=%.2f scipy_eigsh_ms=%.2f speedup=%.3f\n", med[ST_TOTAL],
           med[ST_EIGS], scipy_ms, scipy_ms / med[ST_EIGS]);
    for (int s = 0; s < ST_N; s++) free(t[s]);
    mesh_free(&m);
    geom_operators_free(&ops);
    return 0;
}
