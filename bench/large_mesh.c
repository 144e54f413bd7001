// bench/run large_mesh [--nu 50,64,71,100,128,141] [--zoomout K0:K1] [--step S] [--threads T]
//                      [--dir DIR] [--keep] [--write-only]
//
// The axiomatic match (`dfm match SRC TGT --zoomout K0:K1`, the same library calls) on
// generated meshes of growing size: per size, two shapes of the demo creature
// (train/demo_data.h) sampled independently at geodesic-sphere frequency nu (V = 10·nu² + 2:
// 25,002 / 40,962 / 50,412 / 100,002 / 163,842 / 198,812 vertices for the defaults), each with
// its own remeshing (rotated and jittered sampling, shuffled vertices) and its own pose (limbs
// bent, twist, stretch: a near-isometric deformation), written as OFF files (DIR/off/nu<NU>_a.off,
// _b.off) and read back. With --keep they stay, with their ground truth (DIR/corres/nu<NU>_a.vts,
// _b.vts: line i names the vertex nearest to template point i of 1,000, as the demo dataset) and
// a pairs file DIR/nu<NU>.pairs ("nu<NU>_a nu<NU>_b"), so DIR is a dataset: `dfm match` and
// `dfm precompute` take the OFF files, `dfm eval CKPT --data DIR --pairs DIR/nu<NU>.pairs` scores
// a model on the pair. Without --keep they are removed after the size. --write-only: write and
// keep the files and stop (no match; sizes up to nu = 320, 1,024,002 vertices).
// Each size runs in a child process (its peak resident memory is the child's maxrss).
// Stages (both shapes summed where per shape): read, Laplacian (normalise + cotan L + mass),
// eigenbasis (K = K1 eigenpairs), descriptors (WKS, and the warm-search clusters of
// fmap/nn_cells.h), FM fit (operators + solve), the first point-map search, ZoomOut K0 → K1, as
// fmap_axiomatic_shape_load_pair and fmap_axiomatic_match time them (no operator cache: every
// basis is built); and the mean Euclidean error ×100 (3-D distance on
// the unit-area target, over the 1,000 ground-truth points) before and after ZoomOut, so a
// fast but wrong match shows. Wall and process CPU times are printed (the machine is shared:
// CPU time is the steadier figure). Then the growth exponent of each stage's CPU time
// (log t₂/t₁ over log V₂/V₁) between consecutive sizes and fitted over all of them, and, when both 40,962
// and 163,842 vertices were run, the target: the 164k pair in ≤ 90 s and ≤ 6× the
// 41k pair.
// Last line: "bench large_mesh: V=... total_s=... cpu_s=... exp_total=... exp_search=... peak_mb=...
//            t164k_s=... cpu164k_s=... ratio_164k_41k=... cpu_ratio_164k_41k=...".
#include <errno.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "bench_util.h"
#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "geom/mesh_io.h"
#include "train/demo_data.c"
#include "train/fsutil.c"

enum { ST_READ, ST_LAP, ST_EIGS, ST_DESCR, ST_FIT, ST_SEARCH, ST_ZOOM, ST_TOTAL, N_ST };
static const char *ST_NAME[N_ST] = {"read", "laplacian", "eigenbasis", "descriptors", "fm_fit", "first_search",
                                    "zoomout", "total"};
#define N_GT 1000
#define MAX_SIZES BENCH_LIST_MAX

typedef struct SizeResult {
    int ok, nv_src, nv_tgt;
    double ms[N_ST];   // wall
    double cpu[N_ST];  // process CPU
    double err_fm, err_zo;  // mean Euclidean error x100 before / after ZoomOut
    double peak_mb;         // filled by the parent (child's maxrss)
    char msg[256];
} SizeResult;

// Mean over the ground-truth points of ‖X[map[gs[i]]] − X[gt[i]]‖ on the (unit-area) target ×100.
static double euclid_error(const int *map, const int *gs, const int *gt, int n, const Mesh *tgt) {
    double s = 0;
    for (int i = 0; i < n; i++) {
        const double *a = tgt->verts + 3 * (size_t)map[gs[i]], *b = tgt->verts + 3 * (size_t)gt[i];
        s += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
    }
    return 100.0 * s / n;
}

// DIR/corres/nu<NU>_<a|b>.vts: the 1-based vertex of each template point (train/dataset.h).
static int write_ground_truth(const char *dir, int nu, int s, const int *gt, DfmError *err) {
    char path[4200], vts[N_GT * 12];
    size_t len = 0;
    for (int i = 0; i < N_GT; i++) len += (size_t)snprintf(vts + len, sizeof vts - len, "%d\n", gt[i] + 1);
    snprintf(path, sizeof path, "%s/corres/nu%d_%c.vts", dir, nu, s ? 'b' : 'a');
    return fs_write_atomic(path, vts, len, err);
}

static void run_size(SizeResult *r, int nu, int k0, int k1, int step, const char *dir, bool keep, bool write_only) {
    memset(r, 0, sizeof *r);
    DfmError err = {0};
    DemoDataOptions opt = demo_data_default_options();
    opt.freq_min = opt.freq_max = nu;
    opt.n_gt = N_GT;
    char path[2][4200];
    int gt[2][N_GT];
    for (int s = 0; s < 2; s++) {
        Mesh m;
        snprintf(path[s], sizeof path[s], "%s/off/nu%d_%c.off", dir, nu, s ? 'b' : 'a');
        if (demo_shape_generate(&opt, s, &m, gt[s], NULL, &err) || mesh_write_off(path[s], &m, &err) ||
            (keep && write_ground_truth(dir, nu, s, gt[s], &err))) {
            snprintf(r->msg, sizeof r->msg, "%.250s", err.msg);
            return;
        }
        if (s) r->nv_tgt = m.nv;
        else r->nv_src = m.nv;
        mesh_free(&m);
    }
    if (keep) {
        char pairs[4200], line[64];
        snprintf(pairs, sizeof pairs, "%s/nu%d.pairs", dir, nu);
        int len = snprintf(line, sizeof line, "nu%d_a nu%d_b\n", nu, nu);
        if (fs_write_atomic(pairs, line, (size_t)len, &err)) {
            snprintf(r->msg, sizeof r->msg, "%.250s", err.msg);
            return;
        }
    }
    if (write_only) {
        r->ok = 1;
        return;
    }
    AxiomaticParams fp = fmap_axiomatic_defaults();
    fp.k = k0;
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = k1 > k0 ? k1 : k0;
    sp.wks_k = k0;
    ZoomOutParams zo = {.k_init = k0, .k_final = k1, .step = step};
    AxiomaticShape src, tgt;
    double t0 = dfm_now_ms(), c0 = dfm_cpu_ms();
    if (fmap_axiomatic_shape_load_pair(&src, &tgt, path[0], path[1], &sp, NULL, &err)) {
        snprintf(r->msg, sizeof r->msg, "%.250s", err.msg);
        return;
    }
    int *map = malloc(sizeof(int) * (size_t)src.ops.nv), *map_fm = malloc(sizeof(int) * (size_t)src.ops.nv);
    AxiomaticTimes tm;
    if (!map || !map_fm ||
        fmap_axiomatic_match(map, map_fm, &src, &tgt, &fp, k1 > k0 ? &zo : NULL, &tm, &err)) {
        snprintf(r->msg, sizeof r->msg, "%.250s", map ? err.msg : "out of memory");
        return;
    }
    r->ms[ST_TOTAL] = dfm_now_ms() - t0;
    r->cpu[ST_TOTAL] = dfm_cpu_ms() - c0;
    const AxiomaticShape *sh[2] = {&src, &tgt};
    for (int s = 0; s < 2; s++) {
        const AxiomaticShapeTimes *t = &sh[s]->times;
        const AxiomaticStageTime *st[N_ST] = {&t->read, &t->laplacian, &t->eigs, &t->descr};
        for (int i = 0; i < 4; i++) r->ms[i] += st[i]->wall_ms, r->cpu[i] += st[i]->cpu_ms;
        r->ms[ST_EIGS] += t->cache.wall_ms, r->cpu[ST_EIGS] += t->cache.cpu_ms;
        r->ms[ST_DESCR] += t->fm_ops.wall_ms + t->clusters.wall_ms;
        r->cpu[ST_DESCR] += t->fm_ops.cpu_ms + t->clusters.cpu_ms;
    }
    r->ms[ST_FIT] = tm.fit_ms, r->cpu[ST_FIT] = tm.fit_cpu_ms;
    r->ms[ST_SEARCH] = tm.p2p_ms, r->cpu[ST_SEARCH] = tm.p2p_cpu_ms;
    r->ms[ST_ZOOM] = tm.zoomout_ms, r->cpu[ST_ZOOM] = tm.zoomout_cpu_ms;
    r->err_fm = euclid_error(map_fm, gt[0], gt[1], N_GT, &tgt.mesh);
    r->err_zo = euclid_error(map, gt[0], gt[1], N_GT, &tgt.mesh);
    r->nv_src = src.ops.nv, r->nv_tgt = tgt.ops.nv;
    r->ok = 1;
    free(map), free(map_fm);
    fmap_axiomatic_shape_free(&src), fmap_axiomatic_shape_free(&tgt);
    if (!keep)
        for (int s = 0; s < 2; s++) remove(path[s]);
}

// Least-squares slope of log t against log V.
static double slope(const double *v, const double *t, int n) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int m = 0;
    for (int i = 0; i < n; i++) {
        if (!(t[i] > 0)) continue;
        double x = log(v[i]), y = log(t[i]);
        sx += x, sy += y, sxx += x * x, sxy += x * y, m++;
    }
    if (m < 2) return NAN;
    return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

int main(int argc, char **argv) {
    BenchIntList nus = {.v = {50, 64, 71, 100, 128, 141}, .n = 6, .lo = 4, .hi = DEMO_FREQ_MAX};
    CliKRange zoom = {0};
    int step = 5, threads = 0;
    const char *dir = "build/large_mesh";
    bool keep = false;  // keep the OFF files, their ground truth and the pairs file
    bool write_only = false;  // only write them (--keep), no match: data for `dfm match` / `dfm eval`
    const CliOption options[] = {
        {"nu", 0, CLI_CALL, &nus, "NU1,NU2,...", "the sizes, geodesic-sphere frequencies (default 50,64,71,100,128,141)",
         .call = bench_int_list_option, .what = "up to 16 comma-separated integers in [4, 320]"},
        {"zoomout", 0, CLI_KRANGE, &zoom, "K0:K1", "the fit at K0, ZoomOut to K1 (default 35:50; K0:K0 or none: no ZoomOut)",
         .what = NULL},
        {"step", 0, CLI_INT, &step, "S", "ZoomOut's step (default 5)", .lo = 1, .hi = 1000},
        {"threads", 0, CLI_INT, &threads, "T", "OpenMP threads (default 0: OpenMP's own)", .lo = 0, .hi = 1024},
        {"dir", 0, CLI_STRING, &dir, "DIR", "where the meshes go (default build/large_mesh)", .what = "a directory"},
        {"keep", 0, CLI_FLAG, &keep, NULL, "keep the meshes, their ground truth and a pairs file", .what = NULL},
        {"write-only", 0, CLI_FLAG, &write_only, NULL, "only write and keep them (no match; up to nu 320)", .what = NULL},
    };
    int prc = bench_parse_options("large_mesh", "[--nu 50,64,...] [--zoomout K0:K1] [--step S] [--threads T] [--dir DIR] "
                                  "[--keep] [--write-only]",
                                  "The axiomatic match of `dfm match` on generated demo-creature pairs of growing size.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    int k0 = 35, k1 = 50;
    if (zoom.given) k0 = zoom.none ? 35 : zoom.k0, k1 = zoom.none ? 35 : zoom.k1;
    if (write_only) keep = true;
    const int n_sizes = nus.n;
    DfmError err = {0};
    char sub[2][4200];
    snprintf(sub[0], sizeof sub[0], "%s/off", dir);
    snprintf(sub[1], sizeof sub[1], "%s/corres", dir);
    if (fs_mkdir_p(sub[0], &err) || (keep && fs_mkdir_p(sub[1], &err))) {
        fprintf(stderr, "bench large_mesh: %s\n", err.msg);
        return 1;
    }
    if (threads > 0) omp_set_num_threads(threads);
    printf("bench large_mesh: demo creature pairs, K = %d%s, %d threads, meshes in %s\n", k1 > k0 ? k1 : k0,
           k1 > k0 ? "" : " (no ZoomOut)", threads > 0 ? threads : omp_get_max_threads(), dir);
    if (k1 > k0) printf("ZoomOut %d -> %d, step %d\n", k0, k1, step);
    SizeResult res[MAX_SIZES];
    double vv[MAX_SIZES];
    for (int i = 0; i < n_sizes; i++) {
        int fd[2];
        if (pipe(fd)) return perror("pipe"), 1;
        fflush(stdout);
        pid_t pid = fork();
        if (pid < 0) return perror("fork"), 1;
        if (pid == 0) {  // the child does one size (OpenMP starts here, after the fork)
            close(fd[0]);
            SizeResult r;
            run_size(&r, nus.v[i], k0, k1, step, dir, keep, write_only);
            ssize_t w = write(fd[1], &r, sizeof r);
            _exit(w == (ssize_t)sizeof r ? 0 : 1);
        }
        close(fd[1]);
        SizeResult *r = &res[i];
        memset(r, 0, sizeof *r);
        ssize_t got = read(fd[0], r, sizeof *r);
        close(fd[0]);
        int status = 0;
        struct rusage ru;
        wait4(pid, &status, 0, &ru);
        if (got != (ssize_t)sizeof *r || !r->ok) {
            printf("nu=%d: FAILED %s\n", nus.v[i], got == (ssize_t)sizeof *r ? r->msg : "(child died)");
            return 1;
        }
        r->peak_mb = ru.ru_maxrss / 1024.0;
        vv[i] = 0.5 * (r->nv_src + r->nv_tgt);
        if (write_only) {
            printf("V=%d, %d: written %s/off/nu%d_a.off, _b.off, %s/corres/nu%d_a.vts, _b.vts, %s/nu%d.pairs\n",
                   r->nv_src, r->nv_tgt, dir, nus.v[i], dir, nus.v[i], dir, nus.v[i]);
            continue;
        }
        printf("V=%d: total %.1f s wall, %.1f s CPU, peak %.0f MB, error x100 %.2f -> %.2f\n", r->nv_src,
               r->ms[ST_TOTAL] / 1e3, r->cpu[ST_TOTAL] / 1e3, r->peak_mb, r->err_fm, r->err_zo);
        fflush(stdout);
    }
    if (write_only) {
        printf("bench large_mesh: written=%d (--write-only: no match)\n", n_sizes);
        return 0;
    }
    for (int table = 0; table < 2; table++) {
        printf("\n%s, s (both shapes for read .. descriptors)\n%-13s", table ? "process CPU time" : "wall time", "stage");
        for (int i = 0; i < n_sizes; i++) printf(" %8.0fk", vv[i] / 1e3);
        printf("\n");
        for (int s = 0; s < N_ST; s++) {
            printf("%-13s", ST_NAME[s]);
            for (int i = 0; i < n_sizes; i++) printf(" %9.2f", (table ? res[i].cpu[s] : res[i].ms[s]) / 1e3);
            printf("\n");
        }
    }
    printf("%-13s", "peak MB");
    for (int i = 0; i < n_sizes; i++) printf(" %9.0f", res[i].peak_mb);
    printf("\n\ngrowth exponents of the CPU time (log t2/t1 / log V2/V1; last column: fitted over all sizes)\n%-13s",
           "stage");
    for (int i = 1; i < n_sizes; i++) printf(" %8.0fk", vv[i] / 1e3);
    printf("      fit\n");
    double exps[N_ST];
    for (int s = 0; s < N_ST; s++) {
        printf("%-13s", ST_NAME[s]);
        for (int i = 1; i < n_sizes; i++) {
            double a = res[i - 1].cpu[s], b = res[i].cpu[s];
            if (a > 0 && b > 0) printf(" %9.2f", log(b / a) / log(vv[i] / vv[i - 1]));
            else printf(" %9s", "-");
        }
        double t[MAX_SIZES];
        for (int i = 0; i < n_sizes; i++) t[i] = res[i].cpu[s];
        exps[s] = slope(vv, t, n_sizes);
        printf(" %9.2f\n", exps[s]);
    }
    int i41 = -1, i164 = -1;
    for (int i = 0; i < n_sizes; i++) {
        if (res[i].nv_src == 40962) i41 = i;
        if (res[i].nv_src == 163842) i164 = i;
    }
    double peak = 0;
    for (int i = 0; i < n_sizes; i++) peak = res[i].peak_mb > peak ? res[i].peak_mb : peak;
    char target[300] = "";
    if (i41 >= 0 && i164 >= 0) {
        double t41 = res[i41].ms[ST_TOTAL] / 1e3, t164 = res[i164].ms[ST_TOTAL] / 1e3;
        double c41 = res[i41].cpu[ST_TOTAL] / 1e3, c164 = res[i164].cpu[ST_TOTAL] / 1e3;
        printf("\ntarget: 164k pair %.1f s wall (<= 90 s: %s; CPU %.1f s), %.2fx the 41k pair's %.1f s wall "
               "(<= 6x: %s; CPU ratio %.2f)\n",
               t164, t164 <= 90 ? "yes" : "NO", c164, t164 / t41, t41, t164 / t41 <= 6 ? "yes" : "NO", c164 / c41);
        snprintf(target, sizeof target, " t164k_s=%.1f cpu164k_s=%.1f ratio_164k_41k=%.2f cpu_ratio_164k_41k=%.2f",
                 t164, c164, t164 / t41, c164 / c41);
    }
    printf("\nbench large_mesh: V=");
    for (int i = 0; i < n_sizes; i++) printf("%s%d", i ? "," : "", res[i].nv_src);
    printf(" total_s=");
    for (int i = 0; i < n_sizes; i++) printf("%s%.1f", i ? "," : "", res[i].ms[ST_TOTAL] / 1e3);
    printf(" cpu_s=");
    for (int i = 0; i < n_sizes; i++) printf("%s%.1f", i ? "," : "", res[i].cpu[ST_TOTAL] / 1e3);
    printf(" exp_total=%.2f exp_eigs=%.2f exp_search=%.2f exp_zoomout=%.2f peak_mb=%.0f%s\n", exps[ST_TOTAL],
           exps[ST_EIGS], exps[ST_SEARCH], exps[ST_ZOOM], peak, target);
    return 0;
}
