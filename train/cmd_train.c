// dfm train CONFIG.yaml [--set section.key=value ...] [--resume CHECKPOINT] [--print-config]
//
// Trains DiffusionNet + the FM layer on all ordered pairs of the training shapes
// (issue 6). Writes into the run directory (train.out_dir, default runs/<config name>):
//   config.yaml              the resolved config
//   init.safetensors         the initial weights (step 0), for "error before training"
//   checkpoint.safetensors   every train.checkpoint_every steps and at the end
//   final.safetensors        at the end
//   best.safetensors         with validation (eval.every > 0): the weights of the lowest validation
//                            error so far (its step and error in the metadata, "step" / "val.best_x100")
//   loss.csv, loss.png       the loss terms per step (loss_log.h), and the validation errors
//   INCOMPLETE               from the start of training until final.safetensors is written
// Nothing is written before the inputs are known good (the --resume checkpoint is checked
// first, then the data): a failure there leaves no run directory behind (or the earlier
// run untouched). A directory holding a run is refused unless --resume or --overwrite.
// Resuming: the state at a step boundary is the weights, Adam's moments and step, the
// data RNG (augmentation, descriptor sampling) and the dropout RNG; the pair order of
// an epoch is a function of the seed and the epoch alone. So a resumed run takes exactly
// the steps the uninterrupted run would have taken. The validation state (the best error
// and its step) is in every checkpoint, so a resumed run keeps and replaces best.safetensors
// as the uninterrupted one does.
#include <cblas.h>  // OpenBLAS's, which declares openblas_set_num_threads
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <omp.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include "autograd/adam.h"
#include "core/png_plot.h"
#include "core/timer.h"
#include "train/checkpoint.h"
#include "train/cli_args.h"
#include "train/commands.h"
#include "train/config.h"
#include "train/data_dir.h"
#include "train/dataset.h"
#include "train/demo_data.h"
#include "train/dist.h"
#include "train/fsutil.h"
#include "train/loss_log.h"
#include "train/ops_provider.h"
#include "train/pipeline.h"
#include "train/progress.h"
#include "train/train_batch.h"
#include "train/validation.h"

// ---------------------------------------------------------------- helpers

// The files a run writes into its directory (demo_data/ is not one: it is data).
static const char *const RUN_FILES[] = {"config.yaml",       "init.safetensors", "checkpoint.safetensors",
                                        "final.safetensors", "best.safetensors", "loss.csv",
                                        "loss.png",          "INCOMPLETE"};
#define N_RUN_FILES (int)(sizeof RUN_FILES / sizeof RUN_FILES[0])

static bool fs_file_in(const char *dir, const char *name) {
    char p[DFM_CFG_STR + 64];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fs_exists(p);
}

// "final.safetensors, loss.csv" etc.: the run files present in dir ("" when none).
static void run_files_present(char *buf, size_t n, const char *dir) {
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < N_RUN_FILES; i++)
        if (fs_file_in(dir, RUN_FILES[i])) {
            int w = snprintf(buf + used, n - used, "%s%s", used ? ", " : "", RUN_FILES[i]);
            if (w < 0 || (size_t)w >= n - used) break;
            used += (size_t)w;
        }
}

static int remove_run_files(const char *dir, DfmError *err) {
    for (int i = 0; i < N_RUN_FILES; i++) {
        char p[DFM_CFG_STR + 64];
        snprintf(p, sizeof p, "%s/%s", dir, RUN_FILES[i]);
        if (unlink(p) != 0 && errno != ENOENT)
            return dfm_error_set(err, "--overwrite: cannot remove %s (%s)", p, strerror(errno));
    }
    return 0;
}

// dir/INCOMPLETE: present from the start of a run until its final.safetensors is written.
static int write_incomplete_marker(const char *dir, const char *config_path, DfmError *err) {
    char p[DFM_CFG_STR + 64], text[3 * DFM_CFG_STR + 512];
    snprintf(p, sizeof p, "%s/INCOMPLETE", dir);
    int n = snprintf(text, sizeof text,
                     "This run has not finished: dfm train is running, or it failed or was stopped.\n"
                     "final.safetensors is written (and this file removed) when it finishes.\n"
                     "Continue it with:\n"
                     "  dfm train %s --resume %s/checkpoint.safetensors\n"
                     "(or --resume %s/init.safetensors before its first checkpoint).\n",
                     config_path ? config_path : "CONFIG.yaml", dir, dir);
    return fs_write_atomic(p, text, n > 0 && (size_t)n < sizeof text ? (size_t)n : strlen(text), err);
}

static double peak_rss_mb(void) {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss / 1024.0;
}

static void config_stem(char *out, size_t n, const char *path) {
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    snprintf(out, n, "%s", b);
    char *dot = strrchr(out, '.');
    if (dot && dot != out) *dot = '\0';
}

// val: the validation state, or NULL for a run without validation.
static int save_checkpoint(const char *path, DiffusionNet *net, const Adam *opt, long step, const Rng *data_rng,
                           const Graph *g, const char *yaml, const CheckpointVal *val, DfmError *err) {
    uint64_t words[8];
    memcpy(words, data_rng->s, 4 * sizeof(uint64_t));
    memcpy(words + 4, g->rng.s, 4 * sizeof(uint64_t));
    return checkpoint_save(path, &net->params, opt, step, words, 8, yaml, omp_get_max_threads(), val, err);
}

// ---------------------------------------------------------------- the command

// --set section.key=value, in the order given (later ones win).
typedef struct SetList {
    const char *items[256];
    int n;
} SetList;

static int add_set(const CliOption *o, const char *value, DfmError *err) {
    SetList *l = o->target;
    if (l->n == (int)(sizeof l->items / sizeof l->items[0]))
        return dfm_error_set(err, "given more than %d times", l->n);
    l->items[l->n++] = value;
    return 0;
}

int cmd_train(int argc, char **argv) {
    const char *resume = NULL;
    bool print_only = false, overwrite = false;
    SetList set_list = {.n = 0};
    const CliOption options[] = {
        {"set", 0, CLI_CALL, &set_list, "SECTION.KEY=VALUE",
         "override one config value (repeatable; e.g. --set train.steps=100)", .call = add_set,
         .what = "section.key=value"},
        {"resume", 0, CLI_STRING, &resume, "CHECKPOINT",
         "continue the run in train.out_dir from this checkpoint (its checkpoint.safetensors)",
         .what = "a checkpoint file"},
        {"overwrite", 0, CLI_FLAG, &overwrite, NULL,
         "replace a run already in train.out_dir (its run files are removed first; demo_data is kept)",
         .what = NULL},
        {"print-config", 0, CLI_FLAG, &print_only, NULL, "print the resolved config (CONFIG.yaml + --set) and exit",
         .what = NULL},
    };
    const CliCommand cmd = {
        .name = "train",
        .synopsis = "CONFIG.yaml [--set section.key=value ...] [--resume CHECKPOINT | --overwrite]\n"
                    "       dfm train --print-config [CONFIG.yaml] [--set ...]   (print the resolved config and exit)",
        .about = "Trains DiffusionNet + the functional-map layer on all ordered pairs of the training shapes.\n"
                 "Outputs go to train.out_dir (default runs/<config name>): config.yaml, init.safetensors,\n"
                 "checkpoint.safetensors, final.safetensors, loss.csv, loss.png; with validation (eval.every > 0)\n"
                 "also best.safetensors, the weights of the lowest validation error; INCOMPLETE while the run\n"
                 "has not finished. A directory that already holds a run is refused unless --resume continues\n"
                 "it or --overwrite replaces it.\n"
                 "data.dir: \"demo\" generates the procedural demo dataset into <out_dir>/demo_data.",
        .notes = DATA_DIR_RULE_HELP ".",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = 1,
        .pos_names = "CONFIG.yaml",
    };
    const char *pos[1];
    int n_pos, prc = cli_parse(&cmd, argc, argv, pos, &n_pos);
    if (prc != CLI_CONTINUE) return prc;
    const char *config_path = n_pos ? pos[0] : NULL;
    if (!config_path && !print_only)
        return cli_usage_error(&cmd, "no config given (usage: dfm train CONFIG.yaml [options])");
    const char *const *sets = set_list.items;
    const int n_sets = set_list.n;
    DfmError err = {0};
    DfmConfig cfg;
    config_defaults(&cfg);
    if (config_path && config_load_file(&cfg, config_path, &err)) {
        fprintf(stderr, "dfm train: %s\n", err.msg);
        return 1;
    }
    for (int i = 0; i < n_sets; i++)
        if (config_set(&cfg, sets[i], &err)) {
            fprintf(stderr, "dfm train: %s\n", err.msg);
            return 1;
        }
    if (config_validate(&cfg, config_path ? config_path : "(defaults)", &err)) {
        fprintf(stderr, "dfm train: %s\n", err.msg);
        return 1;
    }
    if (print_only) {
        char *y = config_to_yaml(&cfg);
        if (y) fputs(y, stdout);
        free(y);
        return 0;
    }
    // Under mpirun: rank 0 alone writes the run's files and prints (train_batch.h, dist.h).
    Dist dist;
    if (dist_init(&dist, &err)) {
        fprintf(stderr, "dfm train: %s\n", err.msg);
        return 1;
    }
    bool root = dist.rank == 0;
    if (!root && !freopen("/dev/null", "w", stdout)) {
        fprintf(stderr, "dfm train (rank %d): cannot send the output of this rank to /dev/null\n", dist.rank);
        dist_abort(&dist, 1);
    }
    if (cfg.train.threads > 0) {
        omp_set_num_threads(cfg.train.threads);
        openblas_set_num_threads(cfg.train.threads);
    }
    // Run directory: nothing is created in it before the inputs (resume checkpoint, data) are
    // known good, and a fresh run does not replace another run's files unless told to.
    char out_dir[DFM_CFG_STR];
    if (cfg.train.out_dir[0]) {
        snprintf(out_dir, sizeof out_dir, "%s", cfg.train.out_dir);
    } else {
        char stem[256];
        config_stem(stem, sizeof stem, config_path);
        snprintf(out_dir, sizeof out_dir, "runs/%.200s", stem);
    }
    snprintf(cfg.train.out_dir, sizeof cfg.train.out_dir, "%s", out_dir);
    bool out_existed = fs_exists(out_dir);
    if (out_existed && !fs_is_dir(out_dir)) {
        fprintf(stderr, "dfm train: train.out_dir '%s' exists and is not a directory\n", out_dir);
        return 1;
    }
    char held[256];
    run_files_present(held, sizeof held, out_dir);
    if (root && held[0] && !resume && !overwrite) {
        fprintf(stderr,
                "dfm train: the run directory %s already holds a run (%s); continue it with --resume %s/%s, train "
                "elsewhere with --set train.out_dir=DIR, or replace it with --overwrite\n",
                out_dir, held, out_dir,
                fs_file_in(out_dir, "checkpoint.safetensors") ? "checkpoint.safetensors" : "init.safetensors");
        dist_abort(&dist, 1);
        return 1;
    }

    int rc = 1;
    bool started = false;       // config.yaml and the INCOMPLETE marker written: a run exists
    bool created_out = false;   // this command created out_dir (removed again on failure before start)
    bool created_demo = false;  // this command created out_dir/demo_data (same)
    char demo_dir[DFM_CFG_STR + 16] = "";
    char *yaml = NULL;
    char path[DFM_CFG_STR + 64];
    Dataset ds;
    bool ds_open = false;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ops_provider_init(&prov, &pctx, cfg.data.cache_dir);
    ShapeData *kept = NULL;
    double **orient = NULL;  // (ds.n) orientation operators per training shape (the orient term)
    DiffusionNet net;
    memset(&net, 0, sizeof net);
    Adam opt;
    memset(&opt, 0, sizeof opt);
    Graph g;
    graph_init(&g, 0, cfg.train.seed * 0x632BE59BD9B4E019ULL + 7);
    LossLog log = {0};
    int n_pairs = 0;
    TrainBatch tb = {0};
    CheckpointInfo info = {0};
    Validation val;
    memset(&val, 0, sizeof val);
    bool validating = cfg.eval.every > 0 && root;  // validation runs on rank 0 alone
    StepCache cache;  // the shapes' inputs and the pairs' ground-truth maps, computed once
    memset(&cache, 0, sizeof cache);
    CheckpointVal best = {NAN, 0};  // none yet

    // The model, and the checkpoint to resume from (checked first: before any data is built).
    if (diffusion_net_init(&net, pipeline_net_config(&cfg), pipeline_input_channels(&cfg), cfg.train.seed, &err))
        goto done;
    if (adam_init(&opt, &net.params, pipeline_adam_config(&cfg, cfg.train.steps))) {
        dfm_error_set(&err, "out of memory (optimiser)");
        goto done;
    }
    if (resume) {  // the run's own state, train.init included
        if (checkpoint_load(resume, &net.params, &opt, &info, &err)) goto done;
        if (info.n_rng != 8) {
            dfm_error_set(&err, "checkpoint %s: RNG state has %d words, a training checkpoint has 8", resume, info.n_rng);
            goto done;
        }
    } else if (cfg.train.init[0] && pipeline_net_init_from(&net, &cfg, cfg.train.init, &err)) {
        goto done;
    }
    // Data: "demo" means the procedural dataset, generated once into the run directory.
    if (!strcmp(cfg.data.dir, "demo")) {
        snprintf(demo_dir, sizeof demo_dir, "%s/demo_data", out_dir);
        if (root) {  // the other ranks read it once written
            created_demo = !fs_exists(demo_dir);
            if (fs_mkdir_p(out_dir, &err)) goto done;
            created_out = !out_existed;
            DemoDataOptions dopt = demo_data_default_options();
            if (demo_data_write(demo_dir, &dopt, &err)) goto done;
        }
        if (dist_barrier(&dist, &err)) goto done;
        snprintf(cfg.data.dir, sizeof cfg.data.dir, "%.500s", demo_dir);
    }
    char found_dir[PATH_MAX], real_dir[PATH_MAX];
    if (data_dir_resolve(found_dir, sizeof found_dir, cfg.data.dir, &err) < 0) goto done;
    if (!realpath(found_dir, real_dir)) {
        char echo[200];
        snprintf(echo, sizeof echo, "%.*s%s", DFM_ECHO(cfg.data.dir));
        dfm_error_set(&err, "dataset '%s' (data.dir): %s. %s", echo, strerror(errno), DATASET_LAYOUT_HELP);
        goto done;
    }
    if (strlen(real_dir) < sizeof cfg.data.dir) snprintf(cfg.data.dir, sizeof cfg.data.dir, "%s", real_dir);
    yaml = config_to_yaml(&cfg);
    if (!yaml) {
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    printf("# resolved config\n%s\n", yaml);

    if (dataset_open(&ds, cfg.data.dir, cfg.data.train_list, cfg.data.test_list, &err)) goto done;
    ds_open = true;
    if (dataset_split_validation(&ds, cfg.data.val_list, cfg.data.val_last, &err)) goto done;
    if (step_cache_init(&cache, ds.n, &err)) goto done;
    bool supervised = cfg.loss.type == CFG_LOSS_SUPERVISED;
    printf("dataset %s: %d training shapes, %d validation shapes, %d test shapes%s\n", cfg.data.dir, ds.n_train,
           ds.n_val, ds.n_test, ds.has_lists ? "" : " (no split lists: every mesh in both)");
    if (ds.n_train < 2) {
        dfm_error_set(&err, "dataset %s: %d training shapes; training needs at least 2", cfg.data.dir, ds.n_train);
        goto done;
    }
    double t_load = dfm_now_ms();
    if (dataset_load(&ds, ds.train, ds.n_train, supervised, &err)) goto done;
    // Keep the prepared shapes in memory when they are small; otherwise fetch them per step.
    double bytes = 0;
    for (int t = 0; t < ds.n_train; t++) bytes += (double)ds.shapes[ds.train[t]].mesh.nv * cfg.model.k_eig * 24.0;
    bool keep = bytes < 300e6;
    if (dataset_precompute(&ds, ds.train, ds.n_train, cfg.model.k_eig, &prov, keep, stdout, &err)) goto done;
    if (keep) {
        kept = calloc((size_t)ds.n, sizeof *kept);
        if (!kept) {
            dfm_error_set(&err, "out of memory");
            goto done;
        }
        for (int t = 0; t < ds.n_train; t++)
            if (pipeline_shape_prepare(&kept[ds.train[t]], &ds, ds.train[t], &cfg, &prov, &cache, &err)) goto done;
    }
    if (loss_term_active(LOSS_ORIENT, supervised, cfg.loss.weight)) {
        // Fixed per shape: computed once (the shape prepared just for it when not kept).
        orient = calloc((size_t)ds.n, sizeof *orient);
        if (!orient) {
            dfm_error_set(&err, "out of memory");
            goto done;
        }
        for (int t = 0; t < ds.n_train; t++) {
            int i = ds.train[t];
            ShapeData tmp, *sd = kept ? &kept[i] : &tmp;
            if (!kept && pipeline_shape_prepare(&tmp, &ds, i, &cfg, &prov, &cache, &err)) goto done;
            int orc = pipeline_orientation_operators(&orient[i], sd, cfg.loss.orient_wks, &err);
            if (!kept) pipeline_shape_release(&tmp, &prov);
            if (orc) goto done;
        }
    }
    printf("data ready in %.1f s (%s)\n", (dfm_now_ms() - t_load) / 1000,
           keep ? "operators kept in memory" : "operators fetched per step");
    if (validating && validation_init(&val, &ds, &cfg, &prov, stdout, &err)) goto done;
    log.with_val = validating;
    n_pairs = ds.n_train * (ds.n_train - 1);
    long total = train_batch_total_steps(&cfg, n_pairs);
    tb = (TrainBatch){.ds = &ds, .cfg = &cfg, .prov = &prov, .cache = &cache, .kept = kept, .orient = orient,
                      .dist = &dist};
    if (train_batch_init(&tb, &net.params, &err)) goto done;
    opt.cfg.total_steps = total;  // known only now (epochs count pairs); used by the cosine schedule
    if (resume && info.step > total) {
        dfm_error_set(&err, "checkpoint %s is at step %ld, beyond the %ld steps of this config", resume, info.step,
                      total);
        goto done;
    }

    // Only now that the inputs are known good: nothing of an earlier run is replaced by a
    // run that fails on its input. A fresh run (--overwrite) first removes the earlier run's
    // files, so the directory never mixes two runs; INCOMPLETE marks the run until it ends.
    if (root) {
        if (fs_mkdir_p(out_dir, &err)) goto done;
        created_out = created_out || !out_existed;
        if (!resume && held[0] && remove_run_files(out_dir, &err)) goto done;
        snprintf(path, sizeof path, "%s/config.yaml", out_dir);
        if (fs_write_atomic(path, yaml, strlen(yaml), &err)) goto done;
        if (write_incomplete_marker(out_dir, config_path, &err)) goto done;
        started = true;
    }
    printf("model: DiffusionNet %d blocks, width %d, %zu parameters; %ld steps (%d ordered pairs per epoch)\n",
           cfg.model.n_blocks, cfg.model.width, params_count(&net.params), total, n_pairs);
    if (cfg.train.init[0] && !resume) printf("weights: from %s (train.init), a new optimiser\n", cfg.train.init);
    if (cfg.train.batch > 1 || dist.size > 1)
        printf("batch: %d pairs per step over %d rank%s of %d threads\n", cfg.train.batch, dist.size,
               dist.size > 1 ? "s" : "", omp_get_max_threads());
    Rng data_rng;
    rng_seed(&data_rng, cfg.train.seed * 0xD6E8FEB86659FD93ULL + 3);
    long step = 0;
    char ck_path[DFM_CFG_STR + 64], loss_path[DFM_CFG_STR + 64], best_path[DFM_CFG_STR + 64];
    snprintf(ck_path, sizeof ck_path, "%s/checkpoint.safetensors", out_dir);
    snprintf(best_path, sizeof best_path, "%s/best.safetensors", out_dir);
    snprintf(loss_path, sizeof loss_path, "%s/loss.csv", out_dir);
    if (resume) {
        memcpy(data_rng.s, info.rng, 4 * sizeof(uint64_t));
        memcpy(g.rng.s, info.rng + 4, 4 * sizeof(uint64_t));
        step = info.step;
        if (validating && info.has_val) best = info.val;
        if (root && info.config_yaml && strcmp(info.config_yaml, yaml))
            fprintf(stderr, "dfm train: warning: the config differs from the one stored in %s; using %s\n", resume,
                    config_path);
        if (root && info.threads > 0 && info.threads != omp_get_max_threads())
            fprintf(stderr,
                    "dfm train: warning: %s was written by a run with %d threads, this one has %d: results are exact "
                    "per thread count only (partial sums are added in thread order), so the resumed run will differ "
                    "from an uninterrupted one at rounding level; set train.threads: %d to continue it exactly\n",
                    resume, info.threads, omp_get_max_threads(), info.threads);
        if (loss_log_read_csv(&log, loss_path, step) < 0) {
            dfm_error_set(&err, "%s: unreadable (no step column) or out of memory; move it away to resume", loss_path);
            goto done;
        }
        printf("resumed from %s at step %ld\n", resume, step);
    } else if (root) {
        snprintf(path, sizeof path, "%s/init.safetensors", out_dir);
        if (save_checkpoint(path, &net, &opt, 0, &data_rng, &g, yaml, validating ? &best : NULL, &err)) goto done;
    }

    Progress prog;
    progress_init(&prog, stdout, "train", "step", total, step, cfg.train.log_every, -1);
    double t_start = dfm_now_ms();
    long start_step = step;
    while (step < total) {
        double lr = adam_current_lr(&opt);
        PipelineStep r;
        double t0 = dfm_now_ms();
        if (train_batch_step(&tb, &g, &net, &opt, step, &data_rng, &r, &err)) goto done;
        double secs = (dfm_now_ms() - t0) / 1000;
        step++;
        LossRow row = {.step = step, .lr = lr, .total = r.total, .seconds = secs, .val = NAN};
        memcpy(row.term, r.term, sizeof row.term);
        if (validating && (step % cfg.eval.every == 0 || step == total)) {
            double tv = dfm_now_ms();
            if (validation_run(&val, &g, &net, &row.val, &err)) goto done;
            bool better = isnan(best.best_x100) || row.val < best.best_x100;
            if (better) {
                best = (CheckpointVal){row.val, step};
                if (save_checkpoint(best_path, &net, &opt, step, &data_rng, &g, yaml, &best, &err)) goto done;
            }
            char msg[256];
            snprintf(msg, sizeof msg, "validation at step %ld: %.3f (%d pairs, %.1f s)%s", step, row.val, val.n_pairs,
                     (dfm_now_ms() - tv) / 1000, better ? ", the best so far: best.safetensors written" : "");
            progress_message(&prog, msg);
        }
        if (loss_log_push(&log, &row)) {
            dfm_error_set(&err, "out of memory (loss log)");
            goto done;
        }
        char extra[400];
        loss_log_progress_text(extra, sizeof extra, &row, &cfg);
        if (validating && !isnan(best.best_x100)) {
            size_t el = strlen(extra);
            snprintf(extra + el, sizeof extra - el, "  val best %.3f @%ld", best.best_x100, best.best_step);
        }
        progress_update(&prog, step, extra);
        if (root && cfg.train.checkpoint_every > 0 && step % cfg.train.checkpoint_every == 0 && step < total) {
            // The loss log first: a crash between the two leaves a log that is ahead of the
            // checkpoint, and a resume truncates it to the checkpoint's step.
            if (loss_log_write_csv(&log, loss_path, &err)) goto done;
            if (save_checkpoint(ck_path, &net, &opt, step, &data_rng, &g, yaml, validating ? &best : NULL, &err))
                goto done;
        }
    }
    progress_finish(&prog, NULL);
    double train_s = (dfm_now_ms() - t_start) / 1000;
    if (!root) {  // the files and the summary are rank 0's
        rc = 0;
        goto done;
    }
    if (loss_log_write_csv(&log, loss_path, &err)) goto done;
    if (save_checkpoint(ck_path, &net, &opt, step, &data_rng, &g, yaml, validating ? &best : NULL, &err)) goto done;
    snprintf(path, sizeof path, "%s/loss.png", out_dir);
    if (loss_log_plot(&log, &cfg, path, &err)) goto done;
    // final.safetensors last: it exists only for a run that wrote everything.
    snprintf(path, sizeof path, "%s/final.safetensors", out_dir);
    if (save_checkpoint(path, &net, &opt, step, &data_rng, &g, yaml, validating ? &best : NULL, &err)) goto done;
    snprintf(path, sizeof path, "%s/INCOMPLETE", out_dir);
    if (unlink(path) != 0 && errno != ENOENT) {
        dfm_error_set(&err, "cannot remove %s (%s); the run is complete nevertheless", path, strerror(errno));
        goto done;
    }

    // Summary: the mean loss of the first and last 10% of the steps of the log.
    long n10 = log.n / 10 > 0 ? log.n / 10 : 1;
    double first = 0, last = 0;
    for (long i = 0; i < n10 && i < log.n; i++) first += log.rows[i].total / n10;
    for (long i = log.n - n10; i < log.n; i++)
        if (i >= 0) last += log.rows[i].total / n10;
    char c[8][64];
    snprintf(c[0], 64, "%ld", step - start_step);
    snprintf(c[1], 64, "%.1f", train_s);
    snprintf(c[2], 64, "%.3f", step > start_step ? train_s / (double)(step - start_step) : 0);
    snprintf(c[3], 64, "%.4g", first);
    snprintf(c[4], 64, "%.4g", last);
    snprintf(c[5], 64, "%.0f", peak_rss_mb());
    const char *hdr[6] = {"steps run", "seconds", "s/step", "loss first 10%", "loss last 10%", "peak MB"};
    const char *cells[6] = {c[0], c[1], c[2], c[3], c[4], c[5]};
    printf("\n");
    table_print(stdout, 6, hdr, 1, cells);
    printf("\nfinal weights: %s/final.safetensors (evaluate with: dfm eval %s/final.safetensors --test)\n", out_dir,
           out_dir);
    if (validating && !isnan(best.best_x100))
        printf("best weights: %s/best.safetensors, step %ld, validation error x100 %.3f (dfm eval %s/best.safetensors "
               "--val gives it again; --test for the test pairs)\n", out_dir, best.best_step, best.best_x100, out_dir);
    rc = 0;
done:
    if (rc) {
        if (dist.size > 1)
            fprintf(stderr, "dfm train (rank %d of %d): %s\n", dist.rank, dist.size, err.msg);
        else
            fprintf(stderr, "dfm train: %s\n", err.msg);
        if (started) {
            // The run directory holds a run that did not finish; INCOMPLETE says how to go on.
            fprintf(stderr, "dfm train: the run in %s did not finish (%s/INCOMPLETE says how to continue it)\n",
                    out_dir, out_dir);
        } else if (created_out) {
            fs_remove_tree(out_dir);  // made by this command, holds only what it wrote
        } else if (created_demo) {
            fs_remove_tree(demo_dir);
        }
    }
    free(info.config_yaml);
    if (kept)
        for (int i = 0; i < ds.n; i++)
            if (kept[i].shape) pipeline_shape_release(&kept[i], &prov);
    free(kept);
    if (orient)
        for (int i = 0; i < ds.n; i++) free(orient[i]);
    free(orient);
    train_batch_free(&tb);
    loss_log_free(&log);
    adam_free(&opt);
    diffusion_net_free(&net);
    graph_free(&g);
    validation_free(&val, &prov);
    step_cache_free(&cache);
    if (ds_open) dataset_free(&ds, &prov);
    free(yaml);
    if (rc) dist_abort(&dist, 1);  // a failing rank stops all of them (after its message)
    dist_finalize(&dist);
    return rc;
}
