// bench/run train_step [supervised|unsupervised|wtfm] [REPS] [section.key=value ...]: one
// training step of dfm train (both shapes' DiffusionNet forward, FM layer both ways, loss,
// backward, Adam) on the FAUST_r pair tr_reg_000 -> tr_reg_001 (about 5k vertices each) with
// the committed config configs/faust_r_<name>.yaml and the overrides given (as dfm train
// --set, e.g. fmap.layer=geomfmaps to time the same step with the other FM layer), 2 threads;
// medians over REPS steps after 2 warm-up steps. Also the whole step as dfm train takes it on FAUST_r, whose operators are fetched
// per step (80 shapes' do not fit its in-memory budget): both shapes prepared from the
// operator cache (with the step cache of dfm train: inputs and ground-truth maps computed
// once per shape / pair, train/step_cache.h), the step, both released (full_ms, of which
// prepare_ms). Comparator measured in the same run: the PyTorch DiffusionNet reference
// (bench/diffusionnet_torch.py) forward+backward on one shape, 2 threads; the ratio is
// step_ms / (2 × its fwdbwd_ms), i.e. against the network part of a PyTorch step.
// *_cpu_ms: the process CPU time (both threads) of the same, which a loaded machine inflates far
// less than the wall time.
// Last line: "bench train_step: step_ms=… fwd_ms=… bwd_ms=… full_ms=… prepare_ms=… step_cpu_ms=…
// full_cpu_ms=… prepare_cpu_ms=… peak_mb=… ratio_torch=…".
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#include "core/timer.h"
#include "train/checkpoint.h"
#include "train/config.h"
#include "train/dataset.h"
#include "train/fsutil.h"
#include "train/loss_terms.h"
#include "train/step_cache.h"
#include "train/ops_provider.h"
#include "train/pairs_file.h"
#include "train/pipeline.h"
#include "train/progress.h"

#include <cblas.h>  // OpenBLAS's, which declares openblas_set_num_threads

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int main(int argc, char **argv) {
    const char *loss = argc > 1 ? argv[1] : "supervised";
    int reps = argc > 2 ? atoi(argv[2]) : 7;
    if (reps < 1 || reps > 1000) reps = 7;
    const char *src = getenv("DFM_SOURCE_DIR");
    const char *data = getenv("DFM_DATA");
    if (!src) src = ".";
    if (!data) data = "../shared/data";
    char dir[4096], cfg_path[4096];
    snprintf(dir, sizeof dir, "%s/FAUST_r", data);
    snprintf(cfg_path, sizeof cfg_path, "%s/configs/faust_r_%s.yaml", src, loss);
    if (!fs_is_dir(dir)) {
        fprintf(stderr, "SKIPPED: no FAUST_r data in %s (set DFM_DATA)\n", data);
        return 77;
    }
    omp_set_num_threads(2);
    openblas_set_num_threads(2);
    DfmError err = {0};
    DfmConfig cfg;
    config_defaults(&cfg);
    if (config_load_file(&cfg, cfg_path, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    for (int a = 3; a < argc; a++)
        if (config_set(&cfg, argv[a], &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 2;
        }
    if (argc > 3 && config_validate(&cfg, cfg_path, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 2;
    }
    Dataset ds;
    if (dataset_open(&ds, dir, "train.txt", "test.txt", &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    int which[2] = {dataset_find(&ds, "tr_reg_000"), dataset_find(&ds, "tr_reg_001")};
    OpsProviderCtx pctx;
    OpsProvider prov;
    ops_provider_init(&prov, &pctx, cfg.data.cache_dir);
    ShapeData x, y;
    StepCache cache;
    DiffusionNet net;
    Adam opt;
    Graph g;
    if (dataset_load(&ds, which, 2, true, &err) ||
        dataset_precompute(&ds, which, 2, cfg.model.k_eig, &prov, false, NULL, &err) ||
        step_cache_init(&cache, ds.n, &err) ||
        pipeline_shape_prepare(&x, &ds, which[0], &cfg, &prov, &cache, &err) ||
        pipeline_shape_prepare(&y, &ds, which[1], &cfg, &prov, &cache, &err) ||
        diffusion_net_init(&net, pipeline_net_config(&cfg), pipeline_input_channels(&cfg), 1, &err)) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    // The orientation term's operators: fixed per shape, computed once (as dfm train does).
    double *orient[2] = {NULL, NULL};
    if (loss_term_active(LOSS_ORIENT, cfg.loss.type == CFG_LOSS_SUPERVISED, cfg.loss.weight) &&
        (pipeline_orientation_operators(&orient[0], &x, cfg.loss.orient_wks, &err) ||
         pipeline_orientation_operators(&orient[1], &y, cfg.loss.orient_wks, &err))) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    x.orient = orient[0], y.orient = orient[1], x.n_orient = y.n_orient = PIPELINE_N_ORIENT;
    if (adam_init(&opt, &net.params, adam_default_config())) return 1;
    graph_init(&g, 0, 1);
    Rng rng;
    rng_seed(&rng, 1);
    double *st = malloc(sizeof(double) * (size_t)reps), *fw = malloc(sizeof(double) * (size_t)reps),
           *bw = malloc(sizeof(double) * (size_t)reps), *sc = malloc(sizeof(double) * (size_t)reps);
    for (int r = -2; r < reps; r++) {
        PipelineStep s;
        double t0 = dfm_now_ms(), c0 = dfm_cpu_ms();
        if (pipeline_train_step(&g, &net, &opt, &cfg, &x, &y, &cache, &rng, &s, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        double t = dfm_now_ms() - t0;
        if (r >= 0) {
            st[r] = t;
            sc[r] = dfm_cpu_ms() - c0;
            fw[r] = s.fwd_ms;
            bw[r] = s.bwd_ms;
        }
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double peak = ru.ru_maxrss / 1024.0;
    double step_ms = median(st, reps), fwd_ms = median(fw, reps), bwd_ms = median(bw, reps);
    // The whole step of dfm train on FAUST_r: prepare both shapes from the operator cache, step, release.
    double *fu = malloc(sizeof(double) * (size_t)reps), *pr = malloc(sizeof(double) * (size_t)reps);
    double *fc = malloc(sizeof(double) * (size_t)reps), *pc = malloc(sizeof(double) * (size_t)reps);
    for (int r = -2; r < reps; r++) {
        PipelineStep s;
        ShapeData tx, ty;
        double t0 = dfm_now_ms(), c0 = dfm_cpu_ms();
        if (pipeline_shape_prepare(&tx, &ds, which[0], &cfg, &prov, &cache, &err) ||
            pipeline_shape_prepare(&ty, &ds, which[1], &cfg, &prov, &cache, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        double t1 = dfm_now_ms(), c1 = dfm_cpu_ms();
        tx.orient = orient[0], ty.orient = orient[1], tx.n_orient = ty.n_orient = PIPELINE_N_ORIENT;
        if (pipeline_train_step(&g, &net, &opt, &cfg, &tx, &ty, &cache, &rng, &s, &err)) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        pipeline_shape_release(&tx, &prov);
        pipeline_shape_release(&ty, &prov);
        if (r >= 0) fu[r] = dfm_now_ms() - t0, pr[r] = t1 - t0, fc[r] = dfm_cpu_ms() - c0, pc[r] = c1 - c0;
    }
    double full_ms = median(fu, reps), prep_ms = median(pr, reps), step_cpu = median(sc, reps),
           full_cpu = median(fc, reps), prep_cpu = median(pc, reps);
    printf("the whole step as dfm train takes it on FAUST_r (both shapes prepared from the operator cache, step, "
           "release): median %.1f ms, of which preparing %.1f ms\n", full_ms, prep_ms);
    printf("CPU time (both threads): step %.1f ms, whole step %.1f ms, of which preparing %.1f ms\n", step_cpu,
           full_cpu, prep_cpu);
    printf("dfm train step (%s, layer %s, V = %d and %d, %zu parameters, 2 threads): median %.1f ms (forward %.1f, "
           "backward + Adam %.1f) over %d steps\n", loss, config_layer_name(cfg.fmap.layer), x.ops.nv, y.ops.nv,
           params_count(&net.params), step_ms, fwd_ms, bwd_ms, reps);
    // Comparator: PyTorch DiffusionNet forward+backward on one of the shapes, same run.
    double torch_ms = NAN;
    char cmd[8192];
    snprintf(cmd, sizeof cmd,
             "OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 %s/bench/diffusionnet_torch.py %s 2 %d 2>/dev/null", src,
             ds.shapes[which[0]].path, reps);
    FILE *p = popen(cmd, "r");
    if (p) {
        char line[512];
        while (fgets(line, sizeof line, p)) {
            const char *f = strstr(line, "fwdbwd_ms=");
            if (f) torch_ms = atof(f + 10);
        }
        pclose(p);
    }
    double ratio = step_ms / (2 * torch_ms);
    if (isfinite(torch_ms))
        printf("PyTorch reference DiffusionNet forward+backward, one shape, 2 threads: %.1f ms; dfm step / (2 x that) = "
               "%.3f\n", torch_ms, ratio);
    else
        printf("PyTorch comparator unavailable (python3-torch missing?)\n");
    printf("peak memory %.0f MB (target: step <= 300 ms, peak <= 500 MB); of which the step's graph arena %.0f MB "
           "(peak use %.0f MB)\n", peak, g.arena.reserved / 1048576.0, g.arena.peak / 1048576.0);
    printf("bench train_step: step_ms=%.1f fwd_ms=%.1f bwd_ms=%.1f full_ms=%.1f prepare_ms=%.1f step_cpu_ms=%.1f "
           "full_cpu_ms=%.1f prepare_cpu_ms=%.1f peak_mb=%.0f ratio_torch=%.3f\n", step_ms, fwd_ms, bwd_ms, full_ms,
           prep_ms, step_cpu, full_cpu, prep_cpu, peak, ratio);
    free(fu);
    free(pr);
    free(fc);
    free(pc);
    free(sc);
    free(st);
    free(fw);
    free(bw);
    pipeline_shape_release(&x, &prov);
    pipeline_shape_release(&y, &prov);
    step_cache_free(&cache);
    free(orient[0]);
    free(orient[1]);
    adam_free(&opt);
    diffusion_net_free(&net);
    graph_free(&g);
    dataset_free(&ds, &prov);
    return 0;
}
