// bench/run fmap [--reps N] [--no-torch]: the functional-map kernels on a real FAUST_r pair
// (tr_reg_080 → tr_reg_081, ~5k vertices each, unit area).
//
//  layer    FM layer forward + backward, k = 30, P = 128, both directions (C_xy and C_yx),
//           through the autograd op (float tensors, double solve), Laplacian mask μ = 1e-3
//           (also printed: the resolvent mask, μ = 100 as ULRSSM). A, B = ΦᵀMF from smooth
//           random features: F_x = tanh(Φ_x G), F_y = tanh(Φ_y C_gt G) (the same functions
//           carried to y through the ground-truth map).
//           Comparators measured in this run: (a) the same math done naively, one LAPACKE_dposv
//           per row in forward and again per row in backward (no batching, no reuse of the
//           factors); (b) PyTorch (/usr/bin/python3, bench/fmap_torch.py) on the same A, B:
//           the per-row loop of the public GeomFmaps / ULRSSM layers and a batched solve;
//           it also checks dfm's C against its float64 result.
//  wtfm     the WTFM layer (wtfm_layer.h) in the same setting, nf = 5 Meyer scales, μ = 0 (the
//           paper): its Eq. 8 solve (wtfm_ms) and the exact least-squares solve (wtfm_lstsq_ms);
//           the paper reports "no measurable overhead" over the plain layer.
//  sinkhorn the Sinkhorn alignment loss (sinkhorn_loss.h) forward + backward on C_gt, both
//           directions, ε = 0.02, T = 10, on 500 and 1000 random vertices per shape.
//  (SURFMNet loss forward + backward on the layer's maps and the 5k-vertex features: printed.)
//  p2p      point map y → x from C_gt (k = 30), fmap_pointmap_from_C (pointmap.h).
//  zoomout  ZoomOut 35 → 110, step 5, all vertices, from C_gt (k = 35), fmap_zoomout, against the
//           same ZoomOut with brute-force searches (zoomout_brute_ms, the same maps).
// Medians over repetitions. Last line: "bench fmap: layer_ms=… p2p_ms=… zoomout_ms=… … wtfm_ms=…
// wtfm_lstsq_ms=… ratio_wtfm=… sinkhorn500_ms=… sinkhorn1000_ms=…".
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "autograd/graph.h"
#include "autograd/ops.h"
#include "autograd/params.h"
#include "core/rng.h"
#include "core/timer.h"
#include "fmap/fmap_gt.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/fmap_solve.h"
#include "fmap/ops/coupling.h"
#include "fmap/ops/losses.h"
#include "fmap/pointmap.h"
#include "fmap/ops/sinkhorn_loss.h"
#include "fmap/spectral.h"
#include "fmap/ops/wtfm_layer.h"
#include "fmap/zoomout.h"
#include "geom/eigen.h"
#include "geom/laplacian.h"
#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/vts_io.h"
#include "bench/bench_util.h"

enum { KBIG = 110, K = 30, P = 128 };

typedef struct Shape {
    Mesh m;
    double *mass, *evals, *evecs;  // (V), (KBIG), (V, KBIG)
    int *gt, n_gt;
} Shape;

static int load_shape(Shape *s, const char *data, const char *name, DfmError *err) {
    char path[1024];
    memset(s, 0, sizeof *s);
    snprintf(path, sizeof path, "%s/FAUST_r/off/%s.off", data, name);
    if (mesh_read(path, &s->m, err) || mesh_normalize(&s->m, NULL, err)) return -1;
    SparseD L;
    s->mass = malloc(sizeof(double) * s->m.nv);
    s->evals = malloc(sizeof(double) * KBIG);
    s->evecs = malloc(sizeof(double) * (size_t)s->m.nv * KBIG);
    if (!s->mass || !s->evals || !s->evecs) return dfm_error_set(err, "out of memory");
    if (geom_cotan_laplacian(&s->m, &L, s->mass, err)) return -1;
    int rc = geom_eigs(&L, s->mass, KBIG, 0, s->evals, s->evecs, err);
    sparse_free(&L);
    if (rc) return -1;
    snprintf(path, sizeof path, "%s/FAUST_r/corres/%s.vts", data, name);
    return vts_read(path, s->m.nv, &s->gt, &s->n_gt, err);
}


// ---- the layer through the autograd op ----

typedef struct LayerData {
    double a[K * P], b[K * P];  // (K, P) double A, B
    double evx[K], evy[K];
    double w1[K * K], w2[K * K];  // loss weights
} LayerData;

// wtfm: 0 the plain layer, 1 the WTFM layer with the paper's solve, 2 with the lstsq solve.
static double time_layer_op(const LayerData *ld, FmapMaskKind mask, double mu, int wtfm, int reps, Graph *g,
                            DfmError *err) {
    ParamSet ps;
    params_init(&ps);
    Tensor *a = params_add(&ps, "A", K, P), *b = params_add(&ps, "B", K, P);
    for (int i = 0; i < K * P; i++) a->data[i] = (real)ld->a[i], b->data[i] = (real)ld->b[i];
    real w1[K * K], w2[K * K];
    for (int i = 0; i < K * K; i++) w1[i] = (real)ld->w1[i], w2[i] = (real)ld->w2[i];
    FmapLayerOptions opt = fmap_layer_default_options();
    opt.mask = mask;
    opt.mu = mu;
    WtfmLayerOptions wo = wtfm_layer_default_options();
    wo.fm = opt;
    wo.solve = wtfm == 2 ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER;
    double *t = malloc(sizeof(double) * reps);
    int rc = 0;
    for (int r = 0; r < reps + 3 && rc == 0; r++) {
        graph_reset(g);
        params_zero_grad(&ps);
        double t0 = dfm_now_ms();
        Tensor *cxy, *cyx;
        int lrc = wtfm ? wtfm_layer_both(g, a, b, ld->evx, ld->evy, wo, &cxy, &cyx)
                       : fmap_layer_both(g, a, b, ld->evx, ld->evy, opt, &cxy, &cyx);
        if (lrc != 0) {
            rc = -1;
            break;
        }
        Tensor *loss = ag_add(g, ag_sum(g, ag_mul(g, cxy, graph_const(g, K, K, w1))),
                              ag_sum(g, ag_mul(g, cyx, graph_const(g, K, K, w2))));
        if (graph_backward(g, loss) != 0) rc = -1;
        double dt = dfm_now_ms() - t0;
        if (r >= 3) t[r - 3] = dt;  // 3 warm-up runs
    }
    if (rc) dfm_error_set(err, "%s", g->err.msg);
    double med = rc ? NAN : bench_median(t, reps);
    free(t);
    params_free(&ps);
    return med;
}

// ---- the naive comparator: one dposv per row, forward and backward ----

static void naive_direction(double *ga, double *gb, const double *a, const double *b, const double *d,
                            double mu, const double *w) {
    double aat[K * K], c[K * K], h[K * K], s[K * K];
    for (int u = 0; u < K; u++)
        for (int v = 0; v < K; v++) {
            double acc = 0;
            for (int j = 0; j < P; j++) acc += a[u * P + j] * a[v * P + j];
            aat[u * K + v] = acc;
        }
    for (int i = 0; i < K; i++) {  // forward: S_i c_i = A b_iᵀ, one dposv each
        memcpy(s, aat, sizeof s);
        for (int u = 0; u < K; u++) {
            s[u * K + u] += mu * d[i * K + u];
            double acc = 0;
            for (int j = 0; j < P; j++) acc += a[u * P + j] * b[i * P + j];
            c[i * K + u] = acc;
        }
        LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', K, 1, s, K, c + i * K, 1);
    }
    for (int i = 0; i < K; i++) {  // backward: h_i = S_i⁻¹ g_i, factorising again
        memcpy(s, aat, sizeof s);
        for (int u = 0; u < K; u++) s[u * K + u] += mu * d[i * K + u], h[i * K + u] = w[i * K + u];
        LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', K, 1, s, K, h + i * K, 1);
    }
    // gb = H A; ga = Hᵀ B − (Hᵀ C + Cᵀ H) A, as plain loops.
    for (int i = 0; i < K; i++)
        for (int j = 0; j < P; j++) {
            double acc = 0;
            for (int u = 0; u < K; u++) acc += h[i * K + u] * a[u * P + j];
            gb[i * P + j] += acc;
        }
    double t[K * K];
    for (int u = 0; u < K; u++)
        for (int v = 0; v < K; v++) {
            double acc = 0;
            for (int i = 0; i < K; i++) acc += h[i * K + u] * c[i * K + v] + c[i * K + u] * h[i * K + v];
            t[u * K + v] = acc;
        }
    for (int u = 0; u < K; u++)
        for (int j = 0; j < P; j++) {
            double acc = 0;
            for (int i = 0; i < K; i++) acc += h[i * K + u] * b[i * P + j];
            for (int v = 0; v < K; v++) acc -= t[u * K + v] * a[v * P + j];
            ga[u * P + j] += acc;
        }
}

static double time_naive(const LayerData *ld, const double *dxy, const double *dyx, double mu, int reps) {
    double *t = malloc(sizeof(double) * reps);
    static double ga[K * P], gb[K * P];
    for (int r = 0; r < reps + 3; r++) {
        memset(ga, 0, sizeof ga);
        memset(gb, 0, sizeof gb);
        double t0 = dfm_now_ms();
        naive_direction(ga, gb, ld->a, ld->b, dxy, mu, ld->w1);
        naive_direction(gb, ga, ld->b, ld->a, dyx, mu, ld->w2);
        double dt = dfm_now_ms() - t0;
        if (r >= 3) t[r - 3] = dt;
    }
    double med = bench_median(t, reps);
    free(t);
    return med;
}

int main(int argc, char **argv) {
    int reps = 101, use_torch = 1;
    bool no_torch = false;
    const CliOption options[] = {
        {"reps", 0, CLI_INT, &reps, "N", "the median of N repetitions (default 101)", .lo = 1, .hi = 1e6},
        {"no-torch", 0, CLI_FLAG, &no_torch, NULL, "skip the PyTorch comparator", .what = NULL},
    };
    int prc = bench_parse_options("fmap", "[--reps N] [--no-torch]",
                                  "The functional-map layer and losses, forward and backward, against PyTorch.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    use_torch = !no_torch;
    const char *data = getenv("DFM_DATA");
    if (!data || !*data) data = "../shared/data";
    DfmError err;
    dfm_error_clear(&err);
    Shape x, y;
    double t0 = dfm_now_ms();
    if (load_shape(&x, data, "tr_reg_080", &err) || load_shape(&y, data, "tr_reg_081", &err)) {
        fprintf(stderr, "bench fmap: %s\n", err.msg);
        return 1;
    }
    printf("pair tr_reg_080 (V=%d) -> tr_reg_081 (V=%d), %d eigenpairs each, loaded in %.0f ms\n", x.m.nv,
           y.m.nv, KBIG, dfm_now_ms() - t0);

    // Ground-truth maps at k = 30 (features, p2p) and 35 (ZoomOut start).
    double cgt30[K * K], cgt35[35 * 35];
    if (fmap_gt_from_correspondences(cgt30, x.evecs, x.m.nv, KBIG, K, y.evecs, y.m.nv, KBIG, K, x.gt, y.gt,
                                     x.n_gt, &err) ||
        fmap_gt_from_correspondences(cgt35, x.evecs, x.m.nv, KBIG, 35, y.evecs, y.m.nv, KBIG, 35, x.gt, y.gt,
                                     x.n_gt, &err)) {
        fprintf(stderr, "bench fmap: %s\n", err.msg);
        return 1;
    }

    // Smooth features: F_x = tanh(Φ_x G), F_y = tanh(Φ_y C_gt G), G (K, P) random.
    LayerData *ld = calloc(1, sizeof *ld);
    Rng rng;
    rng_seed(&rng, 2026);
    double g[K * P], cg[K * P];
    for (int i = 0; i < K * P; i++) g[i] = 4.0 * rng_normal(&rng) / sqrt((double)K);
    for (int i = 0; i < K; i++)
        for (int j = 0; j < P; j++) {
            double acc = 0;
            for (int l = 0; l < K; l++) acc += cgt30[i * K + l] * g[l * P + j];
            cg[i * P + j] = acc;
        }
    double *fx = malloc(sizeof(double) * (size_t)x.m.nv * P), *fy = malloc(sizeof(double) * (size_t)y.m.nv * P);
    for (int v = 0; v < x.m.nv; v++)
        for (int j = 0; j < P; j++) {
            double acc = 0;
            for (int l = 0; l < K; l++) acc += x.evecs[(size_t)v * KBIG + l] * g[l * P + j];
            fx[(size_t)v * P + j] = tanh(acc);
        }
    for (int v = 0; v < y.m.nv; v++)
        for (int j = 0; j < P; j++) {
            double acc = 0;
            for (int l = 0; l < K; l++) acc += y.evecs[(size_t)v * KBIG + l] * cg[l * P + j];
            fy[(size_t)v * P + j] = tanh(acc);
        }
    fmap_spectral_project(ld->a, x.evecs, x.mass, fx, x.m.nv, KBIG, K, P);
    fmap_spectral_project(ld->b, y.evecs, y.mass, fy, y.m.nv, KBIG, K, P);
    memcpy(ld->evx, x.evals, sizeof ld->evx);
    memcpy(ld->evy, y.evals, sizeof ld->evy);
    for (int i = 0; i < K * K; i++) ld->w1[i] = rng_normal(&rng), ld->w2[i] = rng_normal(&rng);

    // ---- layer ----
    Graph gr;
    graph_init(&gr, 0, 1);
    double layer_ms = time_layer_op(ld, FMAP_MASK_LAPLACIAN, 1e-3, 0, reps, &gr, &err);
    double layer_res_ms = time_layer_op(ld, FMAP_MASK_RESOLVENT, 100.0, 0, reps, &gr, &err);
    double wtfm_ms = time_layer_op(ld, FMAP_MASK_LAPLACIAN, 0.0, 1, reps, &gr, &err);
    double wtfm_lstsq_ms = time_layer_op(ld, FMAP_MASK_LAPLACIAN, 0.0, 2, reps, &gr, &err);
    if (isnan(layer_ms) || isnan(layer_res_ms) || isnan(wtfm_ms) || isnan(wtfm_lstsq_ms)) {
        fprintf(stderr, "bench fmap: layer failed: %s\n", err.msg);
        return 1;
    }
    double dxy[K * K], dyx[K * K];
    fmap_mask_build(dxy, FMAP_MASK_LAPLACIAN, ld->evx, ld->evy, K, K, 0.5);
    fmap_mask_build(dyx, FMAP_MASK_LAPLACIAN, ld->evy, ld->evx, K, K, 0.5);
    double naive_ms = time_naive(ld, dxy, dyx, 1e-3, reps);
    // How well the layer's map matches the ground truth on these features (sanity).
    double cxy[K * K], cyx[K * K];
    int bad;
    // dfm's double forward and backward of l = Σ W1 ⊙ C_xy + Σ W2 ⊙ C_yx, for the PyTorch cross-check.
    static double fac_xy[K * K * K], fac_yx[K * K * K], ga[K * P], gb[K * P];
    fmap_solve_rows(cxy, fac_xy, ld->a, P, ld->b, P, dxy, 1e-3, K, K, P, 0, &bad);
    fmap_solve_rows(cyx, fac_yx, ld->b, P, ld->a, P, dyx, 1e-3, K, K, P, 0, &bad);
    fmap_solve_rows_backward(ga, P, gb, P, fac_xy, ld->a, P, ld->b, P, cxy, ld->w1, K, K, P, 0);
    fmap_solve_rows_backward(gb, P, ga, P, fac_yx, ld->b, P, ld->a, P, cyx, ld->w2, K, K, P, 0);
    double num = 0, den = 0;
    for (int i = 0; i < K * K; i++) num += (cxy[i] - cgt30[i]) * (cxy[i] - cgt30[i]), den += cgt30[i] * cgt30[i];
    printf("layer: k=%d P=%d, both directions, forward+backward (median of %d, %s build):\n", K, P, reps,
           DFM_REAL_NAME);
    printf("  dfm op, Laplacian mask mu=1e-3   %8.3f ms\n", layer_ms);
    printf("  dfm op, resolvent mask mu=100    %8.3f ms\n", layer_res_ms);
    printf("  WTFM layer, 5 scales, Eq. 8       %8.3f ms   ratio wtfm/plain %.2f\n", wtfm_ms, wtfm_ms / layer_ms);
    printf("  WTFM layer, 5 scales, lstsq       %8.3f ms   ratio %.2f\n", wtfm_lstsq_ms, wtfm_lstsq_ms / layer_ms);
    printf("  naive (dposv per row, fwd+bwd)   %8.3f ms   ratio naive/dfm %.2f\n", naive_ms, naive_ms / layer_ms);
    printf("  ||C_xy - C_gt|| / ||C_gt|| on these features: %.3g\n", sqrt(num / den));

    double torch_loop = NAN, torch_batched = NAN;
    if (use_torch) {
        const char *src = getenv("DFM_SOURCE_DIR");
        char path[] = "/tmp/dfm_bench_fmap_XXXXXX";
        int fd = mkstemp(path);
        FILE *fp = fd >= 0 ? fdopen(fd, "wb") : NULL;
        if (fp) {
            double hdr[2] = {K, P};
            fwrite(hdr, sizeof(double), 2, fp);
            fwrite(ld->a, sizeof(double), K * P, fp);
            fwrite(ld->b, sizeof(double), K * P, fp);
            fwrite(ld->evx, sizeof(double), K, fp);
            fwrite(ld->evy, sizeof(double), K, fp);
            fwrite(cxy, sizeof(double), K * K, fp);
            fwrite(cyx, sizeof(double), K * K, fp);
            fwrite(ld->w1, sizeof(double), K * K, fp);
            fwrite(ld->w2, sizeof(double), K * K, fp);
            fwrite(ga, sizeof(double), K * P, fp);
            fwrite(gb, sizeof(double), K * P, fp);
            fclose(fp);
            char cmd[2048];
            snprintf(cmd, sizeof cmd, "/usr/bin/python3 %s/bench/fmap_torch.py %s laplacian 1e-3 %d 2>&1",
                     src && *src ? src : ".", path, reps < 30 ? reps : 30);
            FILE *pp = popen(cmd, "r");
            char line[512], last[512] = "";
            while (pp && fgets(line, sizeof line, pp)) {
                if (!strncmp(line, "torch:", 6)) strcpy(last, line);
                else fputs(line, stderr);
            }
            if (pp) pclose(pp);
            remove(path);
            double maxdiff = NAN, graddiff = NAN;
            int threads = 0;
            if (sscanf(last, "torch: loop_ms=%lf batched_ms=%lf threads=%d maxdiff=%lf graddiff=%lf", &torch_loop,
                       &torch_batched, &threads, &maxdiff, &graddiff) == 5) {
                printf("  PyTorch %d thread(s), per-row loop (GeomFmaps/ULRSSM style) %8.3f ms   ratio torch/dfm %.1f\n",
                       threads, torch_loop, torch_loop / layer_ms);
                printf("  PyTorch batched solve             %8.3f ms   ratio torch/dfm %.1f\n", torch_batched,
                       torch_batched / layer_ms);
                printf("  max |C_dfm - C_torch(float64)| = %.3g; backward: max |dA,dB dfm - torch autograd| / max|grad| = %.3g\n",
                       maxdiff, graddiff);
            } else {
                printf("  PyTorch comparator unavailable (%s)\n", last[0] ? last : "no output");
            }
        }
    }

    // ---- SURFMNet loss (informational): the four terms, forward + backward, from fixed C_xy, C_yx
    // and the (V, P) features as differentiable inputs (descriptor term on 20% of them).
    double surf_ms = NAN;
    {
        ParamSet ps;
        params_init(&ps);
        Tensor *tcx = params_add(&ps, "cxy", K, K), *tcy = params_add(&ps, "cyx", K, K);
        Tensor *tfx = params_add(&ps, "fx", x.m.nv, P), *tfy = params_add(&ps, "fy", y.m.nv, P);
        for (int i = 0; i < K * K; i++) tcx->data[i] = (real)cxy[i], tcy->data[i] = (real)cyx[i];
        for (size_t i = 0; i < (size_t)x.m.nv * P; i++) tfx->data[i] = (real)fx[i];
        for (size_t i = 0; i < (size_t)y.m.nv * P; i++) tfy->data[i] = (real)fy[i];
        SurfmnetWeights w = fmap_surfmnet_default_weights();
        SurfmnetShape sx = {{.nv = x.m.nv, .ld = KBIG, .evecs = x.evecs, .mass = x.mass, .evals = x.evals}, tfx},
                      sy = {{.nv = y.m.nv, .ld = KBIG, .evecs = y.evecs, .mass = y.mass, .evals = y.evals}, tfy};
        enum { NREP_S = 11 };
        double ts[NREP_S];
        SurfmnetTerms tm = {0};
        int ok = 1;
        for (int r = 0; r < NREP_S && ok; r++) {
            graph_reset(&gr);
            params_zero_grad(&ps);
            double s0 = dfm_now_ms();
            Tensor *l = fmap_loss_surfmnet(&gr, tcx, tcy, &sx, &sy, &w, &rng, &tm);
            ok = l && graph_backward(&gr, l) == 0;
            ts[r] = dfm_now_ms() - s0;
        }
        if (ok) {
            surf_ms = bench_median(ts, NREP_S);
            printf("SURFMNet loss fwd+bwd (k=%d, V=%d/%d, %d of %d descriptors): %.2f ms; terms of the layer's "
                   "maps: bij %.3g orth %.3g lap %.3g desc %.3g (per entry)\n",
                   K, x.m.nv, y.m.nv, tm.n_desc, P, surf_ms, tm.bij, tm.orth, tm.lap, tm.desc);
        } else {
            printf("SURFMNet loss failed: %s\n", gr.err.msg);
        }
        params_free(&ps);
    }

    // ---- Sinkhorn alignment loss: both directions from C_gt and its transpose ----
    double sink_ms[2] = {NAN, NAN};
    {
        ParamSet ps;
        params_init(&ps);
        Tensor *tcx = params_add(&ps, "cxy", K, K), *tcy = params_add(&ps, "cyx", K, K);
        for (int i = 0; i < K; i++)
            for (int j = 0; j < K; j++) tcx->data[i * K + j] = (real)cgt30[i * K + j], tcy->data[j * K + i] = (real)cgt30[i * K + j];
        int *sx = malloc(sizeof(int) * x.m.nv), *sy = malloc(sizeof(int) * y.m.nv);
        int ns[2] = {500, 1000};
        for (int q = 0; q < 2; q++) {
            enum { NREP_SK = 7 };
            double ts[NREP_SK], lv = NAN;
            int ok = 1;
            for (int r = 0; r < NREP_SK && ok; r++) {
                int n1 = fmap_coupling_sample(sx, x.m.nv, ns[q], &rng), n2 = fmap_coupling_sample(sy, y.m.nv, ns[q], &rng);
                SinkhornShape shx = {{.nv = x.m.nv, .ld = KBIG, .evecs = x.evecs}, sx, n1},
                              shy = {{.nv = y.m.nv, .ld = KBIG, .evecs = y.evecs}, sy, n2};
                graph_reset(&gr);
                params_zero_grad(&ps);
                double s0 = dfm_now_ms();
                Tensor *l = fmap_loss_sinkhorn(&gr, tcx, &shx, &shy, 0.02, 10);
                if (l) l = ag_add(&gr, l, fmap_loss_sinkhorn(&gr, tcy, &shy, &shx, 0.02, 10));
                ok = l && graph_backward(&gr, l) == 0;
                ts[r] = dfm_now_ms() - s0;
                if (ok) lv = l->data[0];
            }
            if (!ok) {
                printf("Sinkhorn loss failed: %s\n", gr.err.msg);
                continue;
            }
            sink_ms[q] = bench_median(ts, NREP_SK);
            printf("Sinkhorn alignment loss fwd+bwd, both directions, %d samples per shape, eps 0.02, T 10: %.1f ms "
                   "(loss of C_gt %.3g)\n", ns[q], sink_ms[q], lv);
        }
        free(sx), free(sy);
        params_free(&ps);
    }

    // ---- p2p ----
    FmapBasis bx = {x.m.nv, KBIG, x.evecs, x.mass, x.evals};
    FmapBasis by = {y.m.nv, KBIG, y.evecs, y.mass, y.evals};
    int *p2p = malloc(sizeof(int) * y.m.nv);
    enum { NREP_P2P = 9, NREP_ZO = 3 };
    double tp[NREP_P2P], tz[NREP_ZO];
    for (int r = 0; r < NREP_P2P; r++) {
        double s = dfm_now_ms();
        if (fmap_pointmap_from_C(p2p, cgt30, K, K, &bx, &by, &err)) {
            fprintf(stderr, "bench fmap: %s\n", err.msg);
            return 1;
        }
        tp[r] = dfm_now_ms() - s;
    }
    double p2p_ms = bench_median(tp, NREP_P2P);
    printf("p2p: C (k=%d) -> point map of %d vertices among %d: %.2f ms (median of %d)\n", K, y.m.nv, x.m.nv,
           p2p_ms, NREP_P2P);

    // ---- zoomout ----
    ZoomOutParams zp = {.k_init = 35, .k_final = KBIG, .step = 5, .n_samples = 0};
    double *czo = malloc(sizeof(double) * KBIG * KBIG);
    for (int r = 0; r < NREP_ZO; r++) {
        double s = dfm_now_ms();
        if (fmap_zoomout(czo, p2p, cgt35, &bx, &by, &zp, &err)) {
            fprintf(stderr, "bench fmap: %s\n", err.msg);
            return 1;
        }
        tz[r] = dfm_now_ms() - s;
    }
    double zoomout_ms = bench_median(tz, NREP_ZO);
    printf("zoomout: %d -> %d step %d, all vertices: %.1f ms (median of %d)\n", zp.k_init, zp.k_final, zp.step,
           zoomout_ms, NREP_ZO);
    // Comparator in the same run: every search by brute force (the same maps).
    ZoomOutParams zb = zp;
    zb.brute_force = 1;
    int *p2p_b = malloc(sizeof(int) * y.m.nv);
    for (int r = 0; r < NREP_ZO; r++) {
        double s = dfm_now_ms();
        if (fmap_zoomout(NULL, p2p_b, cgt35, &bx, &by, &zb, &err)) {
            fprintf(stderr, "bench fmap: %s\n", err.msg);
            return 1;
        }
        tz[r] = dfm_now_ms() - s;
    }
    double zoomout_brute_ms = bench_median(tz, NREP_ZO);
    int zo_diff = 0;
    for (int v = 0; v < y.m.nv; v++) zo_diff += p2p_b[v] != p2p[v];
    printf("zoomout with brute-force searches: %.1f ms (median of %d): warm-started searches %.1fx faster, %d of %d "
           "matches differ\n", zoomout_brute_ms, NREP_ZO, zoomout_brute_ms / zoomout_ms, zo_diff, y.m.nv);
    free(p2p_b);

    printf("bench fmap: layer_ms=%.3f p2p_ms=%.2f zoomout_ms=%.1f layer_resolvent_ms=%.3f naive_layer_ms=%.3f "
           "ratio_naive=%.2f torch_loop_ms=%.3f ratio_torch_loop=%.1f torch_batched_ms=%.3f ratio_torch_batched=%.1f "
           "surfmnet_ms=%.2f zoomout_brute_ms=%.1f ratio_zoomout_brute=%.2f wtfm_ms=%.3f wtfm_lstsq_ms=%.3f "
           "ratio_wtfm=%.2f sinkhorn500_ms=%.1f sinkhorn1000_ms=%.1f\n",
           layer_ms, p2p_ms, zoomout_ms, layer_res_ms, naive_ms, naive_ms / layer_ms, torch_loop,
           torch_loop / layer_ms, torch_batched, torch_batched / layer_ms, surf_ms, zoomout_brute_ms,
           zoomout_brute_ms / zoomout_ms, wtfm_ms, wtfm_lstsq_ms, wtfm_ms / layer_ms, sink_ms[0], sink_ms[1]);
    graph_free(&gr);
    free(ld), free(fx), free(fy), free(p2p), free(czo);
    mesh_free(&x.m), mesh_free(&y.m);
    free(x.mass), free(x.evals), free(x.evecs), free(x.gt);
    free(y.mass), free(y.evals), free(y.evecs), free(y.gt);
    return 0;
}
