// Checkpoints: see checkpoint.h for the tensors and metadata stored.
#include "train/checkpoint.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/safetensors.h"

#define CKPT_FORMAT "dfm.checkpoint.1"

#ifdef DFM_REAL_DOUBLE
#define REAL_DTYPE ST_F64
#else
#define REAL_DTYPE ST_F32
#endif

static char *prefixed(const char *prefix, const char *name) {
    size_t n = strlen(prefix) + strlen(name) + 1;
    char *s = malloc(n);
    if (s) snprintf(s, n, "%s%s", prefix, name);
    return s;
}

int checkpoint_save(const char *path, const ParamSet *ps, const Adam *opt, long step, const uint64_t *rng_words,
                    int n_rng, const char *config_yaml, int threads, const CheckpointVal *val, DfmError *err) {
    DFM_ASSERT(n_rng >= 0 && n_rng <= CKPT_MAX_RNG_WORDS, "n_rng = %d", n_rng);
    StWriter w;
    st_writer_init(&w);
    char **names = calloc((size_t)(2 * ps->n + 1), sizeof *names);
    if (!names) return dfm_error_set(err, "checkpoint %s: out of memory", path);
    for (int i = 0; i < ps->n; i++) {
        const Tensor *t = ps->items[i];
        int64_t shape[2] = {t->rows, t->cols};
        st_writer_add(&w, t->name, REAL_DTYPE, 2, shape, t->data);
    }
    if (opt) {
        for (int i = 0; i < ps->n; i++) {
            const Tensor *t = ps->items[i];
            int64_t shape[2] = {t->rows, t->cols};
            names[2 * i] = prefixed("optim.m.", t->name);
            names[2 * i + 1] = prefixed("optim.v.", t->name);
            if (!names[2 * i] || !names[2 * i + 1]) {
                w.oom = 1;
                break;
            }
            st_writer_add(&w, names[2 * i], REAL_DTYPE, 2, shape, opt->m[i]);
            st_writer_add(&w, names[2 * i + 1], REAL_DTYPE, 2, shape, opt->v[i]);
        }
    }
    if (n_rng > 0) {
        int64_t shape[1] = {n_rng};
        st_writer_add(&w, "rng.state", ST_U64, 1, shape, rng_words);
    }
    char num[32];
    st_writer_meta(&w, "format", CKPT_FORMAT);
    st_writer_meta(&w, "dtype", st_dtype_name(REAL_DTYPE));
    snprintf(num, sizeof num, "%ld", step);
    st_writer_meta(&w, "step", num);
    if (opt) {
        snprintf(num, sizeof num, "%ld", opt->step);
        st_writer_meta(&w, "optim.step", num);
    }
    if (config_yaml) st_writer_meta(&w, "config", config_yaml);
    char tnum[32];
    if (threads > 0) {
        snprintf(tnum, sizeof tnum, "%d", threads);
        st_writer_meta(&w, "threads", tnum);
    }
    char vbest[40], vstep[32];
    if (val) {
        snprintf(vbest, sizeof vbest, "%.17g", val->best_x100);
        snprintf(vstep, sizeof vstep, "%ld", val->best_step);
        st_writer_meta(&w, "val.best_x100", vbest);
        st_writer_meta(&w, "val.best_step", vstep);
    }
    int rc = st_writer_write(&w, path, err);
    st_writer_free(&w);
    for (int i = 0; i < 2 * ps->n; i++) free(names[i]);
    free(names);
    return rc;
}

static void shape_str(char *buf, size_t n, const StTensor *t) {
    size_t u = (size_t)snprintf(buf, n, "(");
    for (int d = 0; d < t->ndim && u < n; d++)
        u += (size_t)snprintf(buf + u, n - u, "%s%lld", d ? ", " : "", (long long)t->shape[d]);
    if (u < n) snprintf(buf + u, n - u, ")");
}

// The file's tensor for `name` must exist as REAL_DTYPE (rows, cols).
static int expect_tensor(const StFile *f, const char *path, const char *name, int rows, int cols, const StTensor **out,
                         DfmError *err) {
    const StTensor *t = st_find(f, name);
    if (!t) return dfm_error_set(err, "checkpoint %s: tensor '%s' is missing (the model expects (%d, %d)); was it saved "
                                      "from a different model configuration?", path, name, rows, cols);
    if (t->dtype != REAL_DTYPE)
        return dfm_error_set(err, "checkpoint %s: tensor '%s' is %s, the model uses %s", path, name,
                             st_dtype_name(t->dtype), st_dtype_name(REAL_DTYPE));
    if (t->ndim != 2 || t->shape[0] != rows || t->shape[1] != cols) {
        char s[96];
        shape_str(s, sizeof s, t);
        return dfm_error_set(err, "checkpoint %s: tensor '%s' has shape %s, the model expects (%d, %d)", path, name, s,
                             rows, cols);
    }
    *out = t;
    return 0;
}

static int parse_long_meta(const StFile *f, const char *path, const char *key, long *out, DfmError *err) {
    const char *v = st_meta_get(f, key);
    if (!v) return dfm_error_set(err, "checkpoint %s: metadata '%s' is missing", path, key);
    char *end;
    errno = 0;
    long x = strtol(v, &end, 10);
    if (errno || *end || !*v || x < 0)
        return dfm_error_set(err, "checkpoint %s: metadata '%s' = '%.*s%s' is not a non-negative integer", path, key,
                             DFM_ECHO(v));
    *out = x;
    return 0;
}

// Opens and checks that it is a dfm checkpoint (format, checksum).
static int open_checked(StFile *f, const char *path, DfmError *err) {
    if (st_read(f, path, err)) return -1;
    const char *fmt = st_meta_get(f, "format");
    if (!fmt || strcmp(fmt, CKPT_FORMAT)) {
        dfm_error_set(err, "checkpoint %s: metadata 'format' is '%.*s%s', expected '%s' (not a dfm checkpoint?)",
                      path, DFM_ECHO(fmt ? fmt : "(absent)"), CKPT_FORMAT);
        st_free(f);
        return -1;
    }
    if (!f->checksum_verified) {
        dfm_error_set(err, "checkpoint %s: no '%s' metadata; dfm checkpoints always carry one (altered file?)", path,
                      ST_CHECKSUM_KEY);
        st_free(f);
        return -1;
    }
    return 0;
}

int checkpoint_open(StFile *f, const char *path, DfmError *err) { return open_checked(f, path, err); }

int checkpoint_write_with_config(const char *src, const char *dst, const char *config_yaml, DfmError *err) {
    StFile f;
    if (open_checked(&f, src, err)) return -1;
    StWriter w;
    st_writer_init(&w);
    bool had_config = false;
    for (int i = 0; i < f.n_meta; i++) {
        if (!strcmp(f.meta[i].key, ST_CHECKSUM_KEY)) continue;  // st_writer_write adds the new one
        bool is_config = !strcmp(f.meta[i].key, "config");
        had_config |= is_config;
        st_writer_meta(&w, f.meta[i].key, is_config ? config_yaml : f.meta[i].value);
    }
    for (int i = 0; i < f.n_tensors; i++) {
        const StTensor *t = &f.tensors[i];
        st_writer_add(&w, t->name, t->dtype, t->ndim, t->shape, st_tensor_data(&f, t));
    }
    int rc = had_config ? st_writer_write(&w, dst, err)
                        : dfm_error_set(err, "checkpoint %s: no stored config to replace", src);
    st_writer_free(&w);
    st_free(&f);
    return rc;
}

int checkpoint_read_config(const char *path, char **yaml, DfmError *err) {
    *yaml = NULL;
    StFile f;
    if (open_checked(&f, path, err)) return -1;
    const char *c = st_meta_get(&f, "config");
    int rc = 0;
    if (!c) rc = dfm_error_set(err, "checkpoint %s: no stored config (metadata 'config')", path);
    else if (!(*yaml = strdup(c))) rc = dfm_error_set(err, "checkpoint %s: out of memory", path);
    st_free(&f);
    return rc;
}

int checkpoint_load(const char *path, ParamSet *ps, Adam *opt, CheckpointInfo *info, DfmError *err) {
    StFile f;
    if (open_checked(&f, path, err)) return -1;
    int rc = checkpoint_load_parsed(&f, path, ps, opt, info, err);
    st_free(&f);
    return rc;
}

int checkpoint_load_parsed(const StFile *f, const char *path, ParamSet *ps, Adam *opt, CheckpointInfo *info,
                           DfmError *err) {
    int rc = 0;
    const StTensor **wt = calloc((size_t)(3 * ps->n + 1), sizeof *wt);  // weights, m, v
    char *name = NULL;
    if (!wt) {
        rc = dfm_error_set(err, "checkpoint %s: out of memory", path);
        goto done;
    }
    // Phase 1: validate everything.
    for (int i = 0; i < ps->n && !rc; i++) {
        const Tensor *t = ps->items[i];
        rc = expect_tensor(f, path, t->name, t->rows, t->cols, &wt[3 * i], err);
        if (rc || !opt) continue;
        for (int mv = 0; mv < 2 && !rc; mv++) {
            free(name);
            name = prefixed(mv ? "optim.v." : "optim.m.", t->name);
            if (!name) rc = dfm_error_set(err, "checkpoint %s: out of memory", path);
            else rc = expect_tensor(f, path, name, t->rows, t->cols, &wt[3 * i + 1 + mv], err);
        }
    }
    // No tensor the model does not know (a sign of a different architecture).
    for (int k = 0; k < f->n_tensors && !rc; k++) {
        const char *n = f->tensors[k].name;
        if (!strcmp(n, "rng.state")) continue;
        const char *base = n;
        if (!strncmp(n, "optim.m.", 8) || !strncmp(n, "optim.v.", 8)) base = n + 8;
        bool known = false;
        for (int i = 0; i < ps->n && !known; i++) known = !strcmp(ps->items[i]->name, base);
        if (!known)
            rc = dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' does not belong to the model (saved from a "
                                    "different model configuration?)", path, DFM_ECHO(n));
    }
    long step = 0, ostep = 0, threads = 0;
    if (!rc) rc = parse_long_meta(f, path, "step", &step, err);
    if (!rc && st_meta_get(f, "threads")) rc = parse_long_meta(f, path, "threads", &threads, err);
    if (!rc && opt) rc = parse_long_meta(f, path, "optim.step", &ostep, err);
    const StTensor *rng = st_find(f, "rng.state");
    if (!rc && rng && (rng->dtype != ST_U64 || rng->ndim != 1 || rng->shape[0] > CKPT_MAX_RNG_WORDS))
        rc = dfm_error_set(err, "checkpoint %s: tensor 'rng.state' must be U64 with at most %d entries", path,
                           CKPT_MAX_RNG_WORDS);
    long vstep = -1;
    double vbest = NAN;
    const char *vb = st_meta_get(f, "val.best_x100");
    if (!rc && vb) {
        char *end;
        vbest = strtod(vb, &end);
        if (*end || end == vb || !(isnan(vbest) || vbest >= 0))
            rc = dfm_error_set(err, "checkpoint %s: metadata 'val.best_x100' = '%.*s%s' is not an error value", path,
                               DFM_ECHO(vb));
        // (-1 with a NAN error: "none yet" as the first version of validation wrote it)
        const char *vs = st_meta_get(f, "val.best_step");
        if (!rc && vs && isnan(vbest) && !strcmp(vs, "-1")) vstep = 0;
        else if (!rc) rc = parse_long_meta(f, path, "val.best_step", &vstep, err);
    }
    const char *cfg = st_meta_get(f, "config");
    char *cfg_copy = NULL;
    if (!rc && info && cfg && !(cfg_copy = strdup(cfg))) rc = dfm_error_set(err, "checkpoint %s: out of memory", path);
    if (rc) goto done;
    // Phase 2: copy.
    for (int i = 0; i < ps->n; i++) {
        Tensor *t = ps->items[i];
        size_t bytes = tensor_numel(t) * sizeof(real);
        memcpy(t->data, st_tensor_data(f, wt[3 * i]), bytes);
        if (opt) {
            memcpy(opt->m[i], st_tensor_data(f, wt[3 * i + 1]), bytes);
            memcpy(opt->v[i], st_tensor_data(f, wt[3 * i + 2]), bytes);
        }
    }
    if (opt) opt->step = ostep;
    if (info) {
        info->step = step;
        info->n_rng = rng ? (int)rng->shape[0] : 0;
        if (rng) memcpy(info->rng, st_tensor_data(f, rng), (size_t)info->n_rng * sizeof(uint64_t));
        info->config_yaml = cfg_copy;
        info->threads = threads > INT_MAX ? INT_MAX : (int)threads;
        info->has_val = vb != NULL;
        info->val = (CheckpointVal){vbest, vstep};
    }
done:
    free(name);
    free(wt);
    return rc;
}
