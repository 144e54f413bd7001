// bench/run heat_geodesics [--mesh tr_reg_080 | --sphere SUBDIV] [--sources N] [--runs 3] [--threads 1]
//
// Heat-method geodesics (geom/heat_geodesics.h) on one normalised FAUST_r mesh (or with
// --sphere, the unit icosphere of SUBDIV subdivisions, e.g. 4: V = 2562; then also the mean
// relative error against great-circle distances beyond two mean edge lengths), from N sources
// (default: every vertex, the evaluation workload), median of --runs runs, with --threads
// OpenMP threads (default 1, so the figure does not depend on what else runs on the machine).
// Comparator in the same run: CHOLMOD's own supernodal factorisation of the same two systems
// (M + tL and L + εM) and cholmod_solve2 on the same blocks of 32 impulse right-hand sides,
// timing only the two solves (no gradients, no divergence): what a pipeline built on CHOLMOD's
// solves would spend at least. Last line:
// "bench heat_geodesics: ms_per_source=… cholmod_solves_ms_per_source=… speedup=… init_ms=…"
// (and sphere_rel_error_pct=… with --sphere), speedup = comparator / ours.
#include <cholmod.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"
#include "core/error.h"
#include "core/timer.h"
#include "geom/heat_geodesics.h"
#include "geom/laplacian.h"
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/shapes.h"
#include "bench/bench_util.h"

// Mean relative error of dist (ns, nv) against great-circle distances on the unit sphere, over
// the vertices farther than `excl` from their source (the smoothed source dominates nearer).
static double sphere_rel_error(const Mesh *m, const double *dist, const int *src, int ns, double excl) {
    double sum = 0;
    long cnt = 0;
    for (int s = 0; s < ns; s++) {
        const double *p = m->verts + 3 * src[s];
        for (int v = 0; v < m->nv; v++) {
            const double *q = m->verts + 3 * v;
            double cx = p[1] * q[2] - p[2] * q[1], cy = p[2] * q[0] - p[0] * q[2], cz = p[0] * q[1] - p[1] * q[0];
            double g = atan2(sqrt(cx * cx + cy * cy + cz * cz), p[0] * q[0] + p[1] * q[1] + p[2] * q[2]);
            if (g < excl) continue;
            sum += fabs(dist[(size_t)s * m->nv + v] - g) / g;
            cnt++;
        }
    }
    return cnt ? sum / cnt : 0;
}

// Mean edge length (each interior edge counted twice).
static double mean_edge(const Mesh *m) {
    double sum = 0;
    for (int f = 0; f < m->nf; f++)
        for (int c = 0; c < 3; c++) {
            const double *a = m->verts + 3 * m->faces[3 * f + c], *b = m->verts + 3 * m->faces[3 * f + (c + 1) % 3];
            sum += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
        }
    return sum / (3.0 * m->nf);
}


// Upper-triangle CSC (= CSR rows read as columns) of alpha·L + beta·diag(d).
static cholmod_sparse *system_matrix(const SparseD *L, double alpha, const double *d, double beta,
                                     cholmod_common *c) {
    int n = L->rows;
    cholmod_sparse *A = cholmod_allocate_sparse(n, n, (size_t)L->nnz, 1, 1, 1, CHOLMOD_REAL, c);
    int *p = A->p, *ii = A->i;
    double *x = A->x;
    int q = 0;
    for (int i = 0; i < n; i++) {
        p[i] = q;
        for (int k = L->rowptr[i]; k < L->rowptr[i + 1]; k++) {
            int j = L->colind[k];
            if (j < i) continue;
            ii[q] = j;
            x[q++] = alpha * L->val[k] + (j == i ? beta * d[i] : 0.0);
        }
    }
    p[n] = q;
    A->stype = -1;  // columns hold rows j >= i: the lower triangle of the symmetric matrix
    return A;
}

int main(int argc, char **argv) {
    const char *mesh_name = "tr_reg_080";
    int ns = -1, runs = 3, threads = 1, sphere = -1;
    const CliOption options[] = {
        {"mesh", 0, CLI_STRING, &mesh_name, "NAME", "the FAUST_r mesh (default tr_reg_080)", .what = "a mesh name"},
        {"sphere", 0, CLI_INT, &sphere, "SUBDIV", "the unit icosphere of SUBDIV subdivisions instead (e.g. 4: V = 2562)",
         .lo = 0, .hi = 8},
        {"sources", 0, CLI_INT, &ns, "N", "this many sources (default: every vertex)", .lo = 1, .hi = 1e9},
        {"runs", 0, CLI_INT, &runs, "R", "the median of R runs (default 3)", .lo = 1, .hi = 1000},
        {"threads", 0, CLI_INT, &threads, "T", "OpenMP threads (default 1)", .lo = 1, .hi = 1024},
    };
    int prc = bench_parse_options("heat_geodesics", "[--mesh NAME | --sphere SUBDIV] [--sources N] [--runs R] [--threads T]",
                                  "Heat-method geodesics against CHOLMOD's own solves of the same two systems.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    omp_set_num_threads(threads);
    const char *data = getenv("DFM_DATA");
    char path[4096];
    snprintf(path, sizeof path, "%s/FAUST_r/off/%s.off", data && *data ? data : "../shared/data", mesh_name);
    Mesh m = {0};
    DfmError err = {0};
    char sphere_name[64];
    if (sphere >= 0) {
        if (sphere > 6 || shapes_icosphere(&m, sphere, 1.0, &err)) {
            fprintf(stderr, "bench heat_geodesics: --sphere %d: %s\n", sphere, sphere > 6 ? "at most 6" : err.msg);
            return 1;
        }
        snprintf(sphere_name, sizeof sphere_name, "the unit icosphere (%d subdivisions)", sphere);
        mesh_name = sphere_name;
    } else if (mesh_read(path, &m, &err) || mesh_normalize(&m, NULL, &err)) {
        fprintf(stderr, "bench heat_geodesics: %s\n", err.msg);
        return 1;
    }
    int nv = m.nv;
    if (ns < 1 || ns > nv) ns = nv;
    SparseD L = {0};
    double *mass = malloc(sizeof(double) * nv);
    if (geom_cotan_laplacian(&m, &L, mass, &err)) {
        fprintf(stderr, "bench heat_geodesics: %s\n", err.msg);
        return 1;
    }
    int *src = malloc(sizeof(int) * ns);
    for (int s = 0; s < ns; s++) src[s] = (int)(((long long)s * nv) / ns);
    double *dist = malloc(sizeof(double) * (size_t)ns * nv);
    memset(dist, 0, sizeof(double) * (size_t)ns * nv);  // touch the pages outside the timings

    double *t_init = malloc(sizeof(double) * runs), *t_ours = malloc(sizeof(double) * runs);
    double *t_chol = malloc(sizeof(double) * runs);
    double *c_ours = malloc(sizeof(double) * runs), *c_chol = malloc(sizeof(double) * runs);
    double tdiff = 0;
    for (int r = 0; r < runs; r++) {
        double t0 = dfm_now_ms();
        HeatGeodesics *hg = heat_geodesics_init(&m, &L, mass, &err);
        double t1 = dfm_now_ms(), q1 = bench_cpu_ms();
        if (!hg || heat_geodesics_distances(hg, src, ns, dist, &err)) {
            fprintf(stderr, "bench heat_geodesics: %s\n", err.msg);
            return 1;
        }
        double t2 = dfm_now_ms();
        c_ours[r] = bench_cpu_ms() - q1;
        t_init[r] = t1 - t0;
        t_ours[r] = t2 - t1;
        tdiff = heat_geodesics_time(hg);
        heat_geodesics_free(hg);
    }

    // Comparator: CHOLMOD supernodal factors and cholmod_solve2 on the same blocks.
    double trL = 0, trM = 0;
    for (int i = 0; i < nv; i++) {
        for (int k = L.rowptr[i]; k < L.rowptr[i + 1]; k++)
            if (L.colind[k] == i) trL += L.val[k];
        trM += mass[i];
    }
    cholmod_common c;
    cholmod_start(&c);
    c.supernodal = CHOLMOD_SUPERNODAL;
    cholmod_sparse *Ah = system_matrix(&L, tdiff, mass, 1.0, &c);
    cholmod_sparse *Ap = system_matrix(&L, 1.0, mass, 1e-8 * trL / trM, &c);
    cholmod_factor *Fh = cholmod_analyze(Ah, &c), *Fp = cholmod_analyze(Ap, &c);
    cholmod_factorize(Ah, Fh, &c);
    cholmod_factorize(Ap, Fp, &c);
    enum { NB = 32 };
    cholmod_dense *B = cholmod_zeros(nv, NB, CHOLMOD_REAL, &c), *X = NULL, *Y = NULL, *E = NULL;
    double *bx = B->x;
    for (int r = 0; r < runs; r++) {
        double t0 = dfm_now_ms(), q0 = bench_cpu_ms();
        for (int s0 = 0; s0 < ns; s0 += NB) {
            int nb = ns - s0 < NB ? ns - s0 : NB;
            memset(bx, 0, sizeof(double) * nv * NB);
            for (int j = 0; j < nb; j++) bx[(size_t)j * nv + src[s0 + j]] = 1.0;
            cholmod_solve2(CHOLMOD_A, Fh, B, NULL, &X, NULL, &Y, &E, &c);
            memcpy(bx, X->x, sizeof(double) * nv * NB);
            cholmod_solve2(CHOLMOD_A, Fp, B, NULL, &X, NULL, &Y, &E, &c);
        }
        t_chol[r] = dfm_now_ms() - t0;
        c_chol[r] = bench_cpu_ms() - q0;
    }
    int super = Fh->is_super;
    cholmod_free_dense(&B, &c);
    cholmod_free_dense(&X, &c);
    cholmod_free_dense(&Y, &c);
    cholmod_free_dense(&E, &c);
    cholmod_free_factor(&Fh, &c);
    cholmod_free_factor(&Fp, &c);
    cholmod_free_sparse(&Ah, &c);
    cholmod_free_sparse(&Ap, &c);
    cholmod_finish(&c);

    double mi = bench_median(t_init, runs), mo = bench_median(t_ours, runs), mc = bench_median(t_chol, runs);
    double co = bench_median(c_ours, runs), cc = bench_median(c_chol, runs);
    printf("heat geodesics on %s (V = %d, F = %d), %d sources, %d thread(s), median of %d runs\n", mesh_name, nv, m.nf,
           ns, threads, runs);
    printf("  init (analysis + factorisations)      %8.1f ms\n", mi);
    printf("  distances (all steps)                  wall %8.1f ms (%.4f ms/source), CPU %8.1f ms (%.4f ms/source)\n",
           mo, mo / ns, co, co / ns);
    printf("  comparator: CHOLMOD %s, 2 solves  wall %8.1f ms (%.4f ms/source), CPU %8.1f ms (%.4f ms/source)\n",
           super ? "supernodal" : "simplicial", mc, mc / ns, cc, cc / ns);
    printf("  ours (full pipeline) vs CHOLMOD's two solves alone: %.2fx (wall), %.2fx (CPU)\n", mc / mo, cc / co);
    char extra[64] = "";
    if (sphere >= 0) {
        double e = sphere_rel_error(&m, dist, src, ns, 2 * mean_edge(&m));
        printf("  mean relative error against great-circle distances beyond 2h: %.4f%%\n", 100 * e);
        snprintf(extra, sizeof extra, " sphere_rel_error_pct=%.4f", 100 * e);
    }
    printf("bench heat_geodesics: ms_per_source=%.4f cholmod_solves_ms_per_source=%.4f speedup=%.3f "
           "cpu_ms_per_source=%.4f cholmod_cpu_ms_per_source=%.4f cpu_speedup=%.3f init_ms=%.1f%s\n",
           mo / ns, mc / ns, mc / mo, co / ns, cc / ns, cc / co, mi, extra);
    free(t_init);
    free(t_ours);
    free(t_chol);
    free(c_ours);
    free(c_chol);
    free(src);
    free(dist);
    free(mass);
    sparse_free(&L);
    mesh_free(&m);
    return 0;
}
