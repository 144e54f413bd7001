// bench/run diffusionnet_memory [--nv 163842,998562] [--graph-max NV] [--c-in C] [--threads T]
//
// Memory and time of one DiffusionNet forward on large meshes, at the shipped models' size
// (width 128, 4 blocks, MLP [128, 128], 128 outputs, K = 128; input C_in = 128 as WKS), in
// evaluation mode: the inference forward (g->record false: each block's intermediates given
// back after the block, diffusion_net.h) and, up to --graph-max vertices (default 200,000; the
// graph needs ~19 KB per vertex), the forward of the training graph (g->record true, every
// intermediate kept for a backward; no backward is run). What dfm match --model, dfm eval and
// libdfm's features pay for the network alone, without the eigensolve: the shape context is
// synthetic (random mass, eigenvalues and "eigenvectors"; gradX and gradY with 6 and 5 entries
// per row in a band, about a mesh's merged pattern), which changes neither the work nor the
// memory of the forward. Each (V, mode) runs in a child process: its maxrss is the peak of that
// forward plus the context and the input (the larger part of those is printed as "Φ+MΦ+x":
// real-typed Φ and M Φ, (V, K) each, and the input (V, C_in); the gradient patterns add
// ~0.2 KB per vertex, and building the context briefly holds Φ in double).
// Per run: the arena's peak (total and per vertex), the child's maxrss, wall and CPU time.
// Last line: "bench diffusionnet_memory: V=... infer_kb_per_vertex=... graph_kb_per_vertex=...
//             infer_peak_mb=... infer_cpu_s=..." (the largest V run; graph: the largest V with it).
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "bench_util.h"
#include "autograd/ops.h"
#include "bench/bench_util.h"
#include "core/rng.h"
#include "core/timer.h"
#include "nn/diffusion_net.h"

#define MAX_SIZES 8
#define BENCH_K 128
#define BENCH_K_STR "128"  // BENCH_K in messages

typedef struct RunResult {
    int ok;
    double arena_mb, ctx_mb, wall_s, cpu_s, maxrss_mb;
    double checksum;  // sum of the outputs: the two modes must agree
    char msg[200];
} RunResult;

// The synthetic context: gradX rows with columns i-3..i+2, gradY with i-2..i+2 (in range),
// random values; mass in [0.5, 1.5), ascending eigenvalues, random Φ of scale 1/sqrt(V).
static int synthetic_ctx(ShapeCtx *ctx, int V, DfmError *err) {
    Rng r;
    rng_seed(&r, 3);
    int K = BENCH_K;
    double *mass = malloc(sizeof(double) * (size_t)V), *evals = malloc(sizeof(double) * K);
    double *evecs = malloc(sizeof(double) * (size_t)V * K);
    SparseD S[2];
    memset(S, 0, sizeof S);
    int rc = -1;
    if (!mass || !evals || !evecs) goto done;
    for (int s = 0; s < 2; s++) {
        S[s].rows = S[s].cols = V;
        S[s].rowptr = calloc((size_t)V + 1, sizeof(int));
        S[s].colind = malloc(sizeof(int) * (size_t)V * 6);
        S[s].val = malloc(sizeof(double) * (size_t)V * 6);
        if (!S[s].rowptr || !S[s].colind || !S[s].val) goto done;
        int q = 0;
        for (int i = 0; i < V; i++) {
            for (int d = -3 + s; d <= 2; d++) {
                int j = i + d;
                if (j < 0 || j >= V) continue;
                S[s].colind[q] = j;
                S[s].val[q++] = rng_uniform(&r) * 2 - 1;
            }
            S[s].rowptr[i + 1] = q;
        }
        S[s].nnz = q;
    }
    for (int i = 0; i < V; i++) mass[i] = (0.5 + rng_uniform(&r)) / V;
    for (int k = 0; k < K; k++) evals[k] = k * 10.0;
    for (size_t i = 0; i < (size_t)V * K; i++) evecs[i] = (rng_uniform(&r) * 2 - 1) * sqrt(3.0);
    rc = shape_ctx_from_arrays(ctx, V, K, K, mass, evals, evecs, &S[0], &S[1], err);
done:
    if (rc && !err->failed) dfm_error_set(err, "out of memory");
    free(mass);
    free(evals);
    free(evecs);
    for (int s = 0; s < 2; s++) free(S[s].rowptr), free(S[s].colind), free(S[s].val);
    return rc;
}

static void run(RunResult *res, int V, int c_in, int record) {
    memset(res, 0, sizeof *res);
    DfmError err = {0};
    ShapeCtx ctx;
    if (synthetic_ctx(&ctx, V, &err)) {
        snprintf(res->msg, sizeof res->msg, "%.190s", err.msg);
        return;
    }
    DiffusionNetConfig cfg = diffusion_net_default_config();
    DiffusionNet net;
    if (diffusion_net_init(&net, cfg, c_in, 1, &err)) {
        snprintf(res->msg, sizeof res->msg, "%.190s", err.msg);
        return;
    }
    Rng r;
    rng_seed(&r, 4);
    for (int b = 0; b < cfg.n_blocks; b++) {
        Tensor *t = net.blocks[b].diffusion.time;
        for (int c = 0; c < t->cols; c++) t->data[c] = (real)(1e-3 * pow(10.0, 2 * rng_uniform(&r)));
    }
    real *input = malloc(sizeof(real) * (size_t)V * c_in);
    if (!input) {
        snprintf(res->msg, sizeof res->msg, "out of memory");
        return;
    }
    for (size_t i = 0; i < (size_t)V * c_in; i++) input[i] = (real)rng_uniform(&r);
    res->ctx_mb = ((double)V * BENCH_K * 2 * sizeof(real) + (double)V * c_in * sizeof(real)) / 1e6;
    Graph g;
    graph_init(&g, 0, 1);
    g.training = false;
    g.record = record;
    double t0 = dfm_now_ms(), c0 = bench_cpu_ms();
    Tensor *y = diffusion_net_forward(&g, &net, &ctx, graph_const(&g, V, c_in, input));
    res->wall_s = (dfm_now_ms() - t0) / 1e3;
    res->cpu_s = (bench_cpu_ms() - c0) / 1e3;
    if (!y) {
        snprintf(res->msg, sizeof res->msg, "%.190s", g.err.msg);
        return;
    }
    for (size_t i = 0; i < tensor_numel(y); i++) res->checksum += y->data[i];
    res->arena_mb = g.arena.peak / 1e6;
    res->ok = 1;
    graph_free(&g);
    free(input);
    diffusion_net_free(&net);
    shape_ctx_free(&ctx);
}

typedef struct SizeList {
    int nv[MAX_SIZES];
    int n;
} SizeList;

// --nv V1,V2,...: each in (BENCH_K, 4000000], at most MAX_SIZES.
static int size_list_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    SizeList *l = o->target;
    l->n = 0;
    for (const char *s = value; *s;) {
        char *end;
        long v = strtol(s, &end, 10);
        if (end == s || v <= BENCH_K || v > 4000000 || l->n == MAX_SIZES || (*end && *end != ',')) return -1;
        l->nv[l->n++] = (int)v;
        s = *end ? end + 1 : end;
    }
    return l->n ? 0 : -1;
}

int main(int argc, char **argv) {
    SizeList sizes = {.nv = {163842, 998562}, .n = 2};
    int graph_max = 200000, c_in = 128, threads = 0;
    const CliOption options[] = {
        {"nv", 0, CLI_CALL, &sizes, "V1,V2,...", "the vertex counts (default 163842,998562)", .call = size_list_option,
         .what = "comma-separated vertex counts in (" BENCH_K_STR ", 4000000]"},
        {"graph-max", 0, CLI_INT, &graph_max, "NV", "the training graph only up to NV vertices (default 200000)",
         .lo = 0, .hi = 4000000},
        {"c-in", 0, CLI_INT, &c_in, "C", "input channels (default 128)", .lo = 1, .hi = 1024},
        {"threads", 0, CLI_INT, &threads, "T", "OpenMP threads (default: all)", .lo = 0, .hi = 1024},
    };
    int prc = bench_parse_options("diffusionnet_memory", "[--nv V1,V2,...] [--graph-max NV] [--c-in C] [--threads T]",
                                  "Memory and time of one DiffusionNet forward (inference, and the training graph) on large meshes.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    const int *nvs = sizes.nv, n_sizes = sizes.n;
    if (threads > 0) omp_set_num_threads(threads);
    printf("bench diffusionnet_memory: width 128, 4 blocks, K = %d, C_in = %d, %d threads, %zu-byte reals\n", BENCH_K,
           c_in, threads > 0 ? threads : omp_get_max_threads(), sizeof(real));
    printf("%9s %-9s %10s %8s %10s %10s %8s %8s\n", "V", "forward", "arena MB", "KB/vert", "Φ+MΦ+x MB", "maxrss MB",
           "wall s", "CPU s");
    double last_infer_kb = NAN, last_graph_kb = NAN, last_infer_mb = NAN, last_cpu = NAN;
    int last_v = 0;
    for (int i = 0; i < n_sizes; i++) {
        double sums[2] = {NAN, NAN};
        for (int record = 0; record <= 1; record++) {
            if (record && nvs[i] > graph_max) continue;
            int fd[2];
            if (pipe(fd)) return perror("pipe"), 1;
            fflush(stdout);
            pid_t pid = fork();
            if (pid < 0) return perror("fork"), 1;
            if (pid == 0) {
                close(fd[0]);
                RunResult r;
                run(&r, nvs[i], c_in, record);
                ssize_t w = write(fd[1], &r, sizeof r);
                _exit(w == (ssize_t)sizeof r ? 0 : 1);
            }
            close(fd[1]);
            RunResult r;
            memset(&r, 0, sizeof r);
            ssize_t got = read(fd[0], &r, sizeof r);
            close(fd[0]);
            int status = 0;
            struct rusage ru;
            wait4(pid, &status, 0, &ru);
            if (got != (ssize_t)sizeof r || !r.ok) {
                printf("V=%d %s: FAILED %s\n", nvs[i], record ? "graph" : "inference",
                       got == (ssize_t)sizeof r ? r.msg : "(child died)");
                return 1;
            }
            r.maxrss_mb = ru.ru_maxrss / 1024.0;
            double kb = r.arena_mb * 1e6 / nvs[i] / 1024.0;
            printf("%9d %-9s %10.0f %8.2f %10.0f %10.0f %8.1f %8.1f\n", nvs[i], record ? "graph" : "inference",
                   r.arena_mb, kb, r.ctx_mb, r.maxrss_mb, r.wall_s, r.cpu_s);
            fflush(stdout);
            sums[record] = r.checksum;
            if (record) {
                last_graph_kb = kb;
            } else {
                last_infer_kb = kb, last_infer_mb = r.maxrss_mb, last_cpu = r.cpu_s, last_v = nvs[i];
            }
        }
        if (!isnan(sums[1]) && sums[0] != sums[1]) {
            printf("V=%d: the two forwards differ (output sums %.17g and %.17g)\n", nvs[i], sums[0], sums[1]);
            return 1;
        }
    }
    printf("bench diffusionnet_memory: V=%d infer_kb_per_vertex=%.2f graph_kb_per_vertex=%.2f infer_peak_mb=%.0f "
           "infer_cpu_s=%.1f\n", last_v, last_infer_kb, last_graph_kb, last_infer_mb, last_cpu);
    return 0;
}
