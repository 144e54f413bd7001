// Config loading: libcyaml parses the YAML and checks its structure (sections are
// mappings, leaves are scalars, no unknown keys, with libyaml's line numbers); every
// leaf is loaded as a string and then typed and range-checked here from one field
// table, so the file, --set and the printer share the same rules.
//
// libcyaml (1.3) has no default values and reports no position for a value it accepted,
// so: (1) every leaf is an optional pointer (NULL = absent = keep the default) and
// (2) the line of a value we reject is found by a small scan of the text for
// "section:" / "  key:" (block style, which is what our configs use; flow style falls
// back to the section's line).
#include "train/config.h"

#include "core/input_file.h"
#include "fmap/zoomout_range.h"
#include "train/loss_terms.h"

#include <cyaml/cyaml.h>
#include <yaml.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum FieldKind { K_INT, K_LONG, K_U64, K_REAL, K_BOOL, K_ENUM, K_STR, K_KRANGE } FieldKind;

typedef struct Field {
    const char *section;
    const char *key;
    FieldKind kind;
    size_t offset;           // into DfmConfig
    double min, max;         // K_INT, K_LONG, K_U64, K_REAL, K_KRANGE (inclusive)
    const char *const *names;  // K_ENUM: names, index = value
    int n_names;
    const char *term;        // a loss term's own parameter: the term's name (printed after its weight)
    bool quiet_default;      // config_to_yaml leaves the key out while it has its default value
} Field;

static const char *const INPUT_NAMES[] = {"xyz", "hks", "wks"};
static const char *const MASK_NAMES[] = {"laplacian", "resolvent"};
static const char *const LOSS_NAMES[] = {"unsupervised", "supervised"};
static const char *const LAYER_NAMES[] = {"geomfmaps", "wtfm"};
static const char *const POINTMAP_NAMES[] = {"fmap", "features"};
static const char *const ORIENT_WKS_NAMES[] = {"first_k", "strided"};
static const char *const SAMPLING_NAMES[] = {"vertex", "area"};
static const char *const WTFM_SOLVE_NAMES[] = {"paper", "lstsq"};
static const char *const OPTIM_NAMES[] = {"adam", "adamw"};
static const char *const SCHED_NAMES[] = {"constant", "step", "cosine"};
static const char *const AXIS_NAMES[] = {"any", "x", "y", "z"};

#define OFF(member) offsetof(DfmConfig, member)
#define NUM(sec, key_, kind_, member, lo, hi) {.section = sec, .key = key_, .kind = kind_, .offset = OFF(member), .min = lo, .max = hi}
#define ENUM(sec, key_, member, names_) \
    {.section = sec, .key = key_, .kind = K_ENUM, .offset = OFF(member), .names = names_, \
     .n_names = (int)(sizeof names_ / sizeof names_[0])}
#define STR(sec, key_, member) {.section = sec, .key = key_, .kind = K_STR, .offset = OFF(member)}
#define BOOLF(sec, key_, member) {.section = sec, .key = key_, .kind = K_BOOL, .offset = OFF(member)}
#define TERM_NUM(key_, kind_, member, lo, hi, term_) \
    {.section = "loss", .key = key_, .kind = kind_, .offset = OFF(member), .min = lo, .max = hi, .term = term_}
// Keys added after checkpoints were shipped: printed only when not at their default, so a
// config that does not use them prints (and is stored in checkpoints) as before.
#define QUIET_NUM(sec, key_, kind_, member, lo, hi) \
    {.section = sec, .key = key_, .kind = kind_, .offset = OFF(member), .min = lo, .max = hi, .quiet_default = true}
#define QUIET_ENUM(sec, key_, member, names_) \
    {.section = sec, .key = key_, .kind = K_ENUM, .offset = OFF(member), .names = names_, \
     .n_names = (int)(sizeof names_ / sizeof names_[0]), .quiet_default = true}
#define QUIET_BOOL(sec, key_, member) {.section = sec, .key = key_, .kind = K_BOOL, .offset = OFF(member), .quiet_default = true}
#define QUIET_STR(sec, key_, member) {.section = sec, .key = key_, .kind = K_STR, .offset = OFF(member), .quiet_default = true}

// Every key but the loss terms' weights, which come from LOSS_TERMS (field_table).
static const Field BASE_FIELDS[] = {
    STR("data", "dir", data.dir),
    STR("data", "train_list", data.train_list),
    STR("data", "test_list", data.test_list),
    STR("data", "cache_dir", data.cache_dir),
    QUIET_STR("data", "val_list", data.val_list),
    QUIET_NUM("data", "val_last", K_INT, data.val_last, 0, 1000000),
    NUM("model", "width", K_INT, model.width, 1, 4096),
    NUM("model", "n_blocks", K_INT, model.n_blocks, 1, 64),
    NUM("model", "mlp_hidden", K_INT, model.mlp_hidden, 1, 4096),
    NUM("model", "dropout", K_REAL, model.dropout, 0, 0.95),
    NUM("model", "out_features", K_INT, model.out_features, 1, 4096),
    NUM("model", "k_eig", K_INT, model.k_eig, 2, 1024),
    ENUM("model", "input", model.input, INPUT_NAMES),
    NUM("model", "n_descr", K_INT, model.n_descr, 1, 512),
    NUM("fmap", "k", K_INT, fmap.k, 2, 1024),
    NUM("fmap", "mu", K_REAL, fmap.mu, 0, 1e6),
    ENUM("fmap", "mask", fmap.mask, MASK_NAMES),
    BOOLF("fmap", "both_directions", fmap.both_directions),
    ENUM("fmap", "layer", fmap.layer, LAYER_NAMES),
    NUM("fmap", "wtfm_scales", K_INT, fmap.wtfm_scales, 1, 32),
    ENUM("fmap", "wtfm_solve", fmap.wtfm_solve, WTFM_SOLVE_NAMES),
    ENUM("loss", "type", loss.type, LOSS_NAMES),
    TERM_NUM("sub_pre", K_REAL, loss.sub_pre, 0, 1, "desc"),
    TERM_NUM("tau", K_REAL, loss.tau, 1e-4, 100, "couple"),
    TERM_NUM("couple_samples", K_INT, loss.couple_samples, 0, 1000000, "couple"),
    {.section = "loss", .key = "orient_wks", .kind = K_ENUM, .offset = OFF(loss.orient_wks), .names = ORIENT_WKS_NAMES,
     .n_names = 2, .term = "orient", .quiet_default = true},
    TERM_NUM("sinkhorn_eps", K_REAL, loss.sinkhorn_eps, 1e-6, 100, "sinkhorn"),
    TERM_NUM("sinkhorn_iters", K_INT, loss.sinkhorn_iters, 0, 10000, "sinkhorn"),
    TERM_NUM("sinkhorn_samples", K_INT, loss.sinkhorn_samples, 0, 1000000, "sinkhorn"),
    {.section = "loss", .key = "sinkhorn_sampling", .kind = K_ENUM, .offset = OFF(loss.sinkhorn_sampling),
     .names = SAMPLING_NAMES, .n_names = 2, .term = "sinkhorn", .quiet_default = true},
    ENUM("optim", "type", optim.type, OPTIM_NAMES),
    NUM("optim", "lr", K_REAL, optim.lr, 1e-12, 10),
    NUM("optim", "beta1", K_REAL, optim.beta1, 0, 0.999999),
    NUM("optim", "beta2", K_REAL, optim.beta2, 0, 0.999999999),
    NUM("optim", "eps", K_REAL, optim.eps, 1e-30, 1),
    NUM("optim", "weight_decay", K_REAL, optim.weight_decay, 0, 10),
    ENUM("optim", "schedule", optim.schedule, SCHED_NAMES),
    NUM("optim", "step_size", K_INT, optim.step_size, 1, 1e9),
    NUM("optim", "gamma", K_REAL, optim.gamma, 1e-6, 1),
    NUM("optim", "min_lr", K_REAL, optim.min_lr, 0, 10),
    NUM("train", "steps", K_LONG, train.steps, 0, 1e12),
    NUM("train", "epochs", K_INT, train.epochs, 0, 1e6),
    QUIET_NUM("train", "batch", K_INT, train.batch, 1, 65536),
    NUM("train", "checkpoint_every", K_INT, train.checkpoint_every, 0, 1e9),
    NUM("train", "seed", K_U64, train.seed, 0, 1.8446744073709552e19),
    NUM("train", "threads", K_INT, train.threads, 0, 1024),
    NUM("train", "log_every", K_INT, train.log_every, 1, 1e9),
    STR("train", "out_dir", train.out_dir),
    BOOLF("train", "augment", train.augment),
    ENUM("train", "augment_axis", train.augment_axis, AXIS_NAMES),
    QUIET_STR("train", "init", train.init),
    NUM("eval", "zoomout", K_KRANGE, eval.zoomout_k0, FMAP_ZOOMOUT_K_MIN, FMAP_ZOOMOUT_K_MAX),
    QUIET_ENUM("eval", "pointmap", eval.pointmap, POINTMAP_NAMES),
    QUIET_NUM("eval", "every", K_INT, eval.every, 0, 1e9),
    QUIET_NUM("eval", "val_pairs", K_INT, eval.val_pairs, 0, 1e9),
    QUIET_NUM("eval", "fmap_k", K_INT, eval.fmap_k, 0, 1024),
    QUIET_NUM("eval", "fmap_mu", K_REAL, eval.fmap_mu, -1, 1e6),
    QUIET_BOOL("eval", "fmap_symmetric", eval.fmap_symmetric),
};
static const char *const SECTIONS[] = {"data", "model", "fmap", "loss", "optim", "train", "eval"};
#define N_SECTIONS (int)(sizeof SECTIONS / sizeof SECTIONS[0])

#define N_BASE_FIELDS (int)(sizeof BASE_FIELDS / sizeof BASE_FIELDS[0])
#define N_FIELDS (N_BASE_FIELDS + LOSS_N_TERMS)

// All keys: BASE_FIELDS with a weight `loss.<weight key>` per entry of LOSS_TERMS. In the
// loss section the keys of no term come first, then each term's weight followed by the
// term's own parameters (the order config_to_yaml prints).
static int loss_term_index(const char *name) {
    for (int t = 0; t < LOSS_N_TERMS; t++)
        if (name && !strcmp(LOSS_TERMS[t].name, name)) return t;
    return -1;
}

static void field_table(Field *out) {
    int n = 0;
    for (int si = 0; si < N_SECTIONS; si++) {
        for (int i = 0; i < N_BASE_FIELDS; i++)  // (a tag naming no term counts as no tag)
            if (loss_term_index(BASE_FIELDS[i].term) < 0 && !strcmp(BASE_FIELDS[i].section, SECTIONS[si]))
                out[n++] = BASE_FIELDS[i];
        if (strcmp(SECTIONS[si], "loss")) continue;
        for (int t = 0; t < LOSS_N_TERMS; t++) {
            out[n++] = (Field){.section = "loss", .key = LOSS_TERMS[t].weight_key, .kind = K_REAL,
                               .offset = OFF(loss.weight) + (size_t)t * sizeof(double), .min = 0, .max = 1e12,
                               .term = LOSS_TERMS[t].name};
            for (int i = 0; i < N_BASE_FIELDS; i++)
                if (loss_term_index(BASE_FIELDS[i].term) == t) out[n++] = BASE_FIELDS[i];
        }
    }
}

bool config_key_at(int i, const char **section, const char **key, const char **term) {
    if (i < 0 || i >= N_FIELDS) return false;
    Field f[N_FIELDS];
    field_table(f);
    *section = f[i].section, *key = f[i].key, *term = f[i].term;
    return true;
}

const char *config_input_name(int v) { return (v >= 0 && v < 3) ? INPUT_NAMES[v] : "?"; }
const char *config_mask_name(int v) { return (v >= 0 && v < 2) ? MASK_NAMES[v] : "?"; }
const char *config_pointmap_name(int v) { return (v >= 0 && v < 2) ? POINTMAP_NAMES[v] : "?"; }
int config_pointmap_parse(const char *s) {
    for (int v = 0; v < 2; v++)
        if (!strcmp(s, POINTMAP_NAMES[v])) return v;
    return -1;
}
const char *config_layer_name(int v) { return (v >= 0 && v < 2) ? LAYER_NAMES[v] : "?"; }
const char *config_loss_name(int v) { return (v >= 0 && v < 2) ? LOSS_NAMES[v] : "?"; }

void config_defaults(DfmConfig *c) {
    memset(c, 0, sizeof *c);
    snprintf(c->data.dir, sizeof c->data.dir, "demo");
    snprintf(c->data.train_list, sizeof c->data.train_list, "train.txt");
    snprintf(c->data.test_list, sizeof c->data.test_list, "test.txt");
    // DiffusionNet reference defaults (docs/math.md §2).
    c->model.width = 128;
    c->model.n_blocks = 4;
    c->model.mlp_hidden = 128;
    c->model.dropout = 0.5;
    c->model.out_features = 128;
    c->model.k_eig = 128;
    c->model.input = CFG_INPUT_XYZ;
    c->model.n_descr = 16;
    // GeomFmaps layer.
    c->fmap.k = 30;
    c->fmap.mu = 1e-3;
    c->eval.fmap_mu = -1;  // fmap.mu
    c->fmap.mask = CFG_MASK_LAPLACIAN;
    c->fmap.both_directions = true;
    c->fmap.layer = CFG_LAYER_GEOMFMAPS;
    c->fmap.wtfm_scales = 5;  // the WTFM paper's Nf on humans
    c->fmap.wtfm_solve = CFG_WTFM_SOLVE_PAPER;
    c->loss.type = CFG_LOSS_UNSUPERVISED;
    for (int t = 0; t < LOSS_N_TERMS; t++) c->loss.weight[t] = LOSS_TERMS[t].default_weight;
    c->loss.sub_pre = 0.2;
    c->loss.tau = 0.07;
    c->loss.couple_samples = 1000;
    c->loss.sinkhorn_eps = 0.02;  // the WTFM authors' 2σ² with σ = 0.1 on mean-normalised distances
    c->loss.sinkhorn_iters = 10;
    c->loss.sinkhorn_samples = 500;
    c->loss.sinkhorn_sampling = CFG_SAMPLING_VERTEX;
    c->optim.type = CFG_OPTIM_ADAM;
    c->optim.lr = 1e-3;
    c->optim.beta1 = 0.9;
    c->optim.beta2 = 0.999;
    c->optim.eps = 1e-8;
    c->optim.weight_decay = 0;
    c->optim.schedule = CFG_SCHED_CONSTANT;
    c->optim.step_size = 1000;
    c->optim.gamma = 0.5;
    c->optim.min_lr = 0;
    c->train.steps = 1000;
    c->train.epochs = 0;
    c->train.batch = 1;
    c->train.checkpoint_every = 500;
    c->train.seed = 0;
    c->train.threads = 0;
    c->train.log_every = 50;
    c->train.augment = true;
    c->train.augment_axis = CFG_AXIS_ANY;
}

// ---------------------------------------------------------------- typed values

static const Field *find_field(const Field *FIELDS, const char *section, const char *key) {
    for (int i = 0; i < N_FIELDS; i++)
        if (!strcmp(FIELDS[i].section, section) && !strcmp(FIELDS[i].key, key)) return &FIELDS[i];
    return NULL;
}

static bool section_exists(const char *section) {
    for (int i = 0; i < N_SECTIONS; i++)
        if (!strcmp(SECTIONS[i], section)) return true;
    return false;
}

// "width, n_blocks, …" for messages.
static void list_keys(const Field *FIELDS, char *buf, size_t n, const char *section) {
    buf[0] = '\0';
    size_t used = 0;
    for (int i = 0; i < N_FIELDS; i++) {
        if (section && strcmp(FIELDS[i].section, section)) continue;
        int w = section ? snprintf(buf + used, n - used, "%s%s", used ? ", " : "", FIELDS[i].key)
                        : snprintf(buf + used, n - used, "%s%s.%s", used ? ", " : "", FIELDS[i].section,
                                   FIELDS[i].key);
        if (w < 0 || (size_t)w >= n - used) break;
        used += (size_t)w;
    }
}

static void list_sections(char *buf, size_t n) {
    buf[0] = '\0';
    size_t used = 0;
    for (int i = 0; i < N_SECTIONS; i++) {
        int w = snprintf(buf + used, n - used, "%s%s", i ? ", " : "", SECTIONS[i]);
        if (w < 0 || (size_t)w >= n - used) break;
        used += (size_t)w;
    }
}

// Describes what a field accepts, e.g. "an integer in [1, 4096]".
static void describe_allowed(char *buf, size_t n, const Field *f) {
    switch (f->kind) {
    case K_INT:
    case K_LONG:
    case K_U64: snprintf(buf, n, "an integer in [%.0f, %.0f]", f->min, f->max); break;
    case K_REAL: snprintf(buf, n, "a number in [%g, %g]", f->min, f->max); break;
    case K_BOOL: snprintf(buf, n, "true or false"); break;
    case K_STR: snprintf(buf, n, "a string of at most %d bytes", DFM_CFG_STR - 1); break;
    case K_KRANGE:
        snprintf(buf, n, "\"%s\", or \"\" for none", FMAP_ZOOMOUT_RANGE_RULE);
        break;
    case K_ENUM: {
        size_t used = (size_t)snprintf(buf, n, "one of ");
        for (int i = 0; i < f->n_names && used < n; i++)
            used += (size_t)snprintf(buf + used, n - used, "%s%s", i ? ", " : "", f->names[i]);
        break;
    }
    }
}

static bool parse_i64(const char *s, long long *out) {
    if (!*s) return false;
    errno = 0;
    char *end;
    long long v = strtoll(s, &end, 10);
    if (errno || *end) return false;
    *out = v;
    return true;
}

// Parses and range-checks `text` for field f and stores it into cfg. On failure writes
// the reason ("expected …") into why and returns -1.
static int field_assign(DfmConfig *cfg, const Field *f, const char *text, char *why, size_t nwhy) {
    char allowed[256];
    describe_allowed(allowed, sizeof allowed, f);
    char *dst = (char *)cfg + f->offset;
    switch (f->kind) {
    case K_INT:
    case K_LONG: {
        long long v;
        if (!parse_i64(text, &v) || (double)v < f->min || (double)v > f->max) break;
        if (f->kind == K_INT) *(int *)dst = (int)v;
        else *(long *)dst = (long)v;
        return 0;
    }
    case K_U64: {
        if (!*text || *text == '-') break;
        errno = 0;
        char *end;
        unsigned long long v = strtoull(text, &end, 10);
        if (errno || *end) break;
        *(uint64_t *)dst = (uint64_t)v;
        return 0;
    }
    case K_REAL: {
        if (!*text) break;
        errno = 0;
        char *end;
        double v = strtod(text, &end);
        if (errno || *end || !isfinite(v) || v < f->min || v > f->max) break;
        *(double *)dst = v;
        return 0;
    }
    case K_BOOL: {
        static const char *const T[] = {"true", "True", "TRUE", "yes", "on", "1"};
        static const char *const F[] = {"false", "False", "FALSE", "no", "off", "0"};
        for (int i = 0; i < 6; i++) {
            if (!strcmp(text, T[i])) { *(bool *)dst = true; return 0; }
            if (!strcmp(text, F[i])) { *(bool *)dst = false; return 0; }
        }
        break;
    }
    case K_ENUM:
        for (int i = 0; i < f->n_names; i++)
            if (!strcmp(text, f->names[i])) {
                *(int *)dst = i;
                return 0;
            }
        break;
    case K_STR:
        if (strlen(text) >= DFM_CFG_STR) break;
        snprintf(dst, DFM_CFG_STR, "%s", text);
        return 0;
    case K_KRANGE: {
        int *k = (int *)dst;  // zoomout_k0, zoomout_k1 are adjacent ints
        if (!*text || !strcmp(text, "none")) {
            k[0] = k[1] = 0;
            return 0;
        }
        DfmError e = {0};
        if (fmap_zoomout_range_parse(text, &k[0], &k[1], &e)) break;  // the rule of dfm eval and match
        return 0;
    }
    }
    snprintf(why, nwhy, "expected %s", allowed);
    return -1;
}

// A value for a message: quoted, cut to DFM_ECHO_MAX bytes with its length when longer, so the
// reason after it always fits in the message.
static void echo_value(char *buf, size_t n, const char *v) {
    size_t l = strlen(v);
    if (l > DFM_ECHO_MAX) snprintf(buf, n, "'%.*s...' (%zu bytes)", DFM_ECHO_MAX, v, l);
    else snprintf(buf, n, "'%s'", v);
}

// ---------------------------------------------------------------- line lookup

// 1-based line of "key:" inside the top-level "section:" (key NULL: the section's
// line), 0 when not found. Understands block-style YAML with comments.
static int find_line(const char *text, size_t len, const char *section, const char *key) {
    int line = 0, sec_line = 0;
    bool in_section = false;
    size_t i = 0;
    while (i < len) {
        line++;
        size_t b = i;
        while (i < len && text[i] != '\n') i++;
        size_t e = i;  // [b, e) is the line
        if (i < len) i++;
        size_t p = b;
        while (p < e && (text[p] == ' ' || text[p] == '\t')) p++;
        if (p == e || text[p] == '#') continue;
        size_t indent = p - b;
        size_t q = p;
        while (q < e && text[q] != ':' && text[q] != ' ' && text[q] != '#') q++;
        if (q == e || text[q] != ':') {
            if (indent == 0) in_section = false;
            continue;
        }
        size_t klen = q - p;
        if (indent == 0) {
            in_section = strlen(section) == klen && !strncmp(text + p, section, klen);
            if (in_section) {
                sec_line = line;
                if (!key) return line;
            }
        } else if (in_section && key && strlen(key) == klen && !strncmp(text + p, key, klen)) {
            return line;
        }
    }
    return sec_line;
}

// ---------------------------------------------------------------- libcyaml schema

// The schema is built at run time from FIELDS: the root holds one pointer per section,
// each section one `char *` per key, in FIELDS order. Absent keys stay NULL.
typedef struct Schema {
    cyaml_schema_field_t root_fields[N_SECTIONS + 1];
    cyaml_schema_field_t sec_fields[N_SECTIONS][N_FIELDS + 1];
    int sec_field_index[N_SECTIONS][N_FIELDS];  // → index into FIELDS
    int n_sec_fields[N_SECTIONS];
    cyaml_schema_value_t root;
} Schema;

static void schema_build(Schema *s, const Field *FIELDS) {
    memset(s, 0, sizeof *s);
    for (int si = 0; si < N_SECTIONS; si++) {
        int n = 0;
        for (int fi = 0; fi < N_FIELDS; fi++) {
            if (strcmp(FIELDS[fi].section, SECTIONS[si])) continue;
            cyaml_schema_field_t *f = &s->sec_fields[si][n];
            f->key = FIELDS[fi].key;
            f->data_offset = (uint32_t)(n * sizeof(char *));
            f->value.type = CYAML_STRING;
            f->value.flags = (enum cyaml_flag)(CYAML_FLAG_POINTER | CYAML_FLAG_OPTIONAL);
            f->value.data_size = sizeof(char);
            f->value.string.min = 0;
            f->value.string.max = CYAML_UNLIMITED;
            s->sec_field_index[si][n] = fi;
            n++;
        }
        s->n_sec_fields[si] = n;  // sec_fields[si][n] stays zeroed: the terminator
        cyaml_schema_field_t *r = &s->root_fields[si];
        r->key = SECTIONS[si];
        r->data_offset = (uint32_t)(si * sizeof(void *));
        r->value.type = CYAML_MAPPING;
        r->value.flags = (enum cyaml_flag)(CYAML_FLAG_POINTER | CYAML_FLAG_OPTIONAL);
        r->value.data_size = (uint32_t)(n * sizeof(char *));
        r->value.mapping.fields = s->sec_fields[si];
    }
    s->root.type = CYAML_MAPPING;
    s->root.flags = CYAML_FLAG_POINTER;
    s->root.data_size = N_SECTIONS * sizeof(void *);
    s->root.mapping.fields = s->root_fields;
}

typedef struct LogBuf {
    char text[768];
    size_t used;
} LogBuf;

// Collects libcyaml's error lines (the message and its backtrace with line numbers).
static void log_capture(cyaml_log_t level, void *ctx, const char *fmt, va_list args) {
    LogBuf *lb = ctx;
    if (level < CYAML_LOG_ERROR || lb->used + 1 >= sizeof lb->text) return;
    int w = vsnprintf(lb->text + lb->used, sizeof lb->text - lb->used, fmt, args);
    if (w < 0) return;
    lb->used += (size_t)w;
    if (lb->used >= sizeof lb->text) lb->used = sizeof lb->text - 1;
}

// Turns libcyaml's multi-line log into one readable line: drops the "Load: " prefixes
// and joins lines with "; ".
static void tidy_log(char *out, size_t n, const char *log) {
    size_t o = 0;
    const char *p = log;
    while (*p && o + 1 < n) {
        while (*p == ' ' || *p == '\n' || *p == '\t') p++;
        if (!strncmp(p, "Load: ", 6)) p += 6;
        if (!strncmp(p, "Backtrace:", 10)) {
            p += 10;
            continue;
        }
        const char *e = strchr(p, '\n');
        size_t l = e ? (size_t)(e - p) : strlen(p);
        if (l == 0) {
            if (!e) break;
            p = e;
            continue;
        }
        if (o && o + 2 < n) {
            out[o++] = ';';
            out[o++] = ' ';
        }
        if (l > n - 1 - o) l = n - 1 - o;
        memcpy(out + o, p, l);
        o += l;
        p += l;
    }
    out[o] = '\0';
}

// A YAML syntax error where libyaml itself finds it. libcyaml reports syntax errors only with
// the position of the last event it accepted (for a tab on line 3 that is line 2), so the text
// is parsed again with libyaml alone, whose problem mark is the offending character (0-based
// line and column there, 1-based here). Returns 1 and fills *line, *col and what, or 0 when
// libyaml finds no syntax error.
static int yaml_syntax_error(const char *text, size_t len, int *line, int *col, char *what, size_t n) {
    yaml_parser_t p;
    if (!yaml_parser_initialize(&p)) return 0;
    yaml_parser_set_input_string(&p, (const unsigned char *)text, len);
    int found = 0;
    for (;;) {
        yaml_event_t ev;
        if (!yaml_parser_parse(&p, &ev)) {
            found = 1;
            *line = (int)p.problem_mark.line + 1;
            *col = (int)p.problem_mark.column + 1;
            snprintf(what, n, "%s%s%s%s", p.problem ? p.problem : "syntax error", p.context ? " (" : "",
                     p.context ? p.context : "", p.context ? ")" : "");
            break;
        }
        int end = ev.type == YAML_STREAM_END_EVENT;
        yaml_event_delete(&ev);
        if (end) break;
    }
    yaml_parser_delete(&p);
    return found;
}

// libcyaml names an unknown key ("Unexpected key: widht") and the enclosing mapping
// field, but gives the line of the mapping, not of the key: find the key's own line and
// list what is allowed there. Returns 0 when the log has not the expected form.
static int unknown_key_error(const Field *FIELDS, const char *text, size_t len, const char *name, const char *log,
                             DfmError *err) {
    const char *k = strstr(log, "Unexpected key: ");
    if (!k) return 0;
    k += strlen("Unexpected key: ");
    char key[64];
    size_t n = 0;
    while (k[n] && k[n] != '\n' && n + 1 < sizeof key) {
        key[n] = k[n];
        n++;
    }
    key[n] = '\0';
    char section[64] = "";
    const char *m = strstr(log, "in mapping field '");
    if (m) {
        m += strlen("in mapping field '");
        size_t l = 0;
        while (m[l] && m[l] != '\'' && l + 1 < sizeof section) {
            section[l] = m[l];
            l++;
        }
        section[l] = '\0';
    }
    if (section[0] && section_exists(section)) {
        char keys[512];
        list_keys(FIELDS, keys, sizeof keys, section);
        int line = find_line(text, len, section, key);
        return dfm_error_set(err, "config %s:%d: unknown key '%s' in section '%s'; allowed keys: %s", name, line, key,
                             section, keys);
    }
    char secs[128];
    list_sections(secs, sizeof secs);
    int line = find_line(text, len, key, NULL);
    return dfm_error_set(err, "config %s:%d: unknown section '%s'; allowed sections: %s", name, line, key, secs);
}

int config_load_string(DfmConfig *cfg, const char *text, size_t len, const char *name, DfmError *err) {
    Schema *s = malloc(sizeof *s);
    if (!s) return dfm_error_set(err, "config %s: out of memory", name);
    Field FIELDS[N_FIELDS];
    field_table(FIELDS);
    schema_build(s, FIELDS);
    LogBuf lb = {.used = 0};
    lb.text[0] = '\0';
    const cyaml_config_t ccfg = {
        .log_fn = log_capture,
        .log_ctx = &lb,
        .mem_fn = cyaml_mem,
        .log_level = CYAML_LOG_ERROR,
        .flags = CYAML_CFG_DEFAULT,
    };
    void **root = NULL;
    int rc = 0;
    // An empty document (or only comments) is refused: a config file that sets nothing is
    // almost always the wrong file (or a truncated one), and training the demo with defaults
    // from it would hide that. (No config file at all, --print-config alone, gives defaults.)
    bool empty = true;
    for (size_t i = 0; i < len && empty;) {
        while (i < len && (text[i] == ' ' || text[i] == '\t' || text[i] == '\r' || text[i] == '\n')) i++;
        if (i < len && text[i] == '#') {
            while (i < len && text[i] != '\n') i++;
        } else if (i < len) {
            empty = false;
        }
    }
    if (empty) {
        free(s);
        return dfm_error_set(err, "config %s: the file is empty (%s): nothing would be set and the defaults "
                                  "would train the demo; write the settings to change (dfm train --print-config "
                                  "shows every key with its default)",
                             name, len ? "only comments and blank lines" : "0 bytes");
    }
    {
        cyaml_err_t e = cyaml_load_data((const uint8_t *)text, len, &ccfg, &s->root, (cyaml_data_t **)&root, NULL);
        if (e != CYAML_OK) {
            char tidy[700], what[300];
            tidy_log(tidy, sizeof tidy, lb.text);
            int line, col;
            // A syntax error anywhere is reported first (libcyaml may stop earlier, at a value of
            // the wrong kind, before libyaml reaches it).
            if (yaml_syntax_error(text, len, &line, &col, what, sizeof what))
                rc = dfm_error_set(err, "config %s:%d:%d: YAML syntax error: %s%s", name, line, col, what,
                                   strstr(what, "tab") ? "; YAML indents with spaces, not tabs" : "");
            if (rc == 0 && e == CYAML_ERR_INVALID_KEY) rc = unknown_key_error(FIELDS, text, len, name, lb.text, err);
            if (rc == 0) rc = dfm_error_set(err, "config %s: %s: %s", name, cyaml_strerror(e), tidy);
            free(s);
            return rc;
        }
    }
    for (int si = 0; si < N_SECTIONS && root && rc == 0; si++) {
        char **vals = root[si];
        if (!vals) continue;
        for (int j = 0; j < s->n_sec_fields[si] && rc == 0; j++) {
            if (!vals[j]) continue;
            const Field *f = &FIELDS[s->sec_field_index[si][j]];
            char why[300];
            if (field_assign(cfg, f, vals[j], why, sizeof why)) {
                int line = find_line(text, len, f->section, f->key);
                char echo[DFM_ECHO_MAX + 40];
                echo_value(echo, sizeof echo, vals[j]);
                rc = dfm_error_set(err, "config %s:%d: %s.%s = %s: %s", name, line, f->section, f->key, echo, why);
            }
        }
    }
    if (root) cyaml_free(&ccfg, &s->root, root, 0);
    free(s);
    if (rc) return rc;
    return config_validate(cfg, name, err);
}

int config_load_file(DfmConfig *cfg, const char *path, DfmError *err) {
    size_t len = 0;
    char *buf = input_file_read_all(path, "config ", (int64_t)16 << 20, &len, err);
    if (!buf) return -1;
    int rc = config_load_string(cfg, buf, len, path, err);
    free(buf);
    return rc;
}

int config_set(DfmConfig *cfg, const char *assignment, DfmError *err) {
    const char *eq = strchr(assignment, '=');
    const char *dot = strchr(assignment, '.');
    if (!eq || !dot || dot > eq)
        return dfm_error_set(err, "--set %.*s%s: expected section.key=value (e.g. --set optim.lr=1e-4)",
                             DFM_ECHO(assignment));
    char section[64], key[64];
    size_t ls = (size_t)(dot - assignment), lk = (size_t)(eq - dot - 1);
    if (ls >= sizeof section || lk >= sizeof key)
        return dfm_error_set(err, "--set %.*s%s: section or key too long", DFM_ECHO(assignment));
    memcpy(section, assignment, ls);
    section[ls] = '\0';
    memcpy(key, dot + 1, lk);
    key[lk] = '\0';
    if (!section_exists(section)) {
        char secs[128];
        list_sections(secs, sizeof secs);
        return dfm_error_set(err, "--set %.*s%s: unknown section '%s'; sections: %s", DFM_ECHO(assignment), section,
                             secs);
    }
    Field FIELDS[N_FIELDS];
    field_table(FIELDS);
    const Field *f = find_field(FIELDS, section, key);
    if (!f) {
        char keys[512];
        list_keys(FIELDS, keys, sizeof keys, section);
        return dfm_error_set(err, "--set %.*s%s: unknown key '%s' in section '%s'; keys: %s", DFM_ECHO(assignment), key,
                             section, keys);
    }
    char why[300], echo[DFM_ECHO_MAX + 40];
    echo_value(echo, sizeof echo, eq + 1);
    if (field_assign(cfg, f, eq + 1, why, sizeof why))
        return dfm_error_set(err, "--set %s.%s = %s: %s", section, key, echo, why);
    return 0;
}

int config_validate(const DfmConfig *c, const char *name, DfmError *err) {
    if (c->fmap.k > c->model.k_eig)
        return dfm_error_set(err, "config %s: fmap.k = %d is larger than model.k_eig = %d (the eigenpairs computed); "
                                  "lower fmap.k or raise model.k_eig", name, c->fmap.k, c->model.k_eig);
    if (c->eval.fmap_k == 1 || c->eval.fmap_k > c->model.k_eig)
        return dfm_error_set(err, "config %s: eval.fmap_k = %d: the map at inference needs 2 <= k <= model.k_eig = %d "
                                  "(or 0: fmap.k)", name, c->eval.fmap_k, c->model.k_eig);
    if (c->eval.fmap_mu < 0 && c->eval.fmap_mu != -1)
        return dfm_error_set(err, "config %s: eval.fmap_mu = %g: the regularisation weight at inference must be >= 0 "
                                  "(or -1: fmap.mu)", name, c->eval.fmap_mu);
    if (c->eval.zoomout_k1 > c->model.k_eig)
        return dfm_error_set(err, "config %s: eval.zoomout = %d:%d needs %d eigenpairs but model.k_eig = %d", name,
                             c->eval.zoomout_k0, c->eval.zoomout_k1, c->eval.zoomout_k1, c->model.k_eig);
    // The paper's WTFM solve without a regulariser (in training, fmap.mu, or at inference,
    // eval.fmap_mu) solves the plain least squares first, which needs P >= k.
    const char *mu_key = c->fmap.mu == 0 ? "fmap.mu" : c->eval.fmap_mu == 0 ? "eval.fmap_mu" : NULL;
    if (mu_key && c->fmap.layer == CFG_LAYER_WTFM && c->fmap.wtfm_solve == CFG_WTFM_SOLVE_PAPER &&
        c->model.out_features < c->fmap.k)
        return dfm_error_set(err, "config %s: fmap.layer = wtfm with fmap.wtfm_solve = paper and %s = 0 solves the "
                                  "plain least squares first, which needs model.out_features (%d) >= fmap.k (%d); "
                                  "raise out_features, lower k, or set %s > 0", name, mu_key, c->model.out_features,
                             c->fmap.k, mu_key);
    if (c->train.steps == 0 && c->train.epochs == 0)
        return dfm_error_set(err, "config %s: train.steps and train.epochs are both 0; set one of them", name);
    bool any = false;
    for (int t = 0; t < LOSS_N_TERMS; t++) any |= loss_term_active(t, c->loss.type == CFG_LOSS_SUPERVISED, c->loss.weight);
    if (!any) {
        char keys[256] = "";
        size_t used = 0;
        for (int t = 0; t < LOSS_N_TERMS; t++)
            if (LOSS_TERMS[t].needs_gt == (c->loss.type == CFG_LOSS_SUPERVISED) && used < sizeof keys)
                used += (size_t)snprintf(keys + used, sizeof keys - used, "%sloss.%s", used ? ", " : "",
                                         LOSS_TERMS[t].weight_key);
        return dfm_error_set(err, "config %s: loss.type = %s but every weight of its terms (%s) is 0: nothing to "
                                  "train; set one of them > 0", name, config_loss_name(c->loss.type), keys);
    }
    if (c->data.val_list[0] && c->data.val_last > 0)
        return dfm_error_set(err, "config %s: data.val_list = '%s' and data.val_last = %d both name validation shapes; "
                                  "keep one", name, c->data.val_list, c->data.val_last);
    if (c->eval.every > 0 && !c->data.val_list[0] && c->data.val_last == 0)
        return dfm_error_set(err, "config %s: eval.every = %d but there are no validation shapes; set data.val_last "
                                  "(the last N training shapes) or data.val_list, or eval.every: 0", name, c->eval.every);
    if (!c->data.dir[0]) return dfm_error_set(err, "config %s: data.dir is empty; give a dataset directory or \"demo\"", name);
    return 0;
}

// ---------------------------------------------------------------- printing

// Shortest "%g" form that reads back to the same double.
static void format_real(char *buf, size_t n, double v) {
    for (int prec = 1; prec <= 17; prec++) {
        snprintf(buf, n, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) return;
    }
}

static void yaml_quote(char *out, size_t n, const char *s) {
    size_t o = 0;
    if (n < 3) return;
    out[o++] = '"';
    for (; *s && o + 3 < n; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') {
            out[o++] = '\\';
            out[o++] = (char)ch;
        } else if (ch < 0x20) {
            if (o + 5 >= n) break;
            o += (size_t)snprintf(out + o, n - o, "\\x%02x", ch);
        } else {
            out[o++] = (char)ch;
        }
    }
    out[o++] = '"';
    out[o] = '\0';
}

// The YAML text of field f's value in c.
static void format_field(char *val, size_t n, const Field *f, const DfmConfig *c) {
    const char *src = (const char *)c + f->offset;
    switch (f->kind) {
    case K_INT: snprintf(val, n, "%d", *(const int *)src); break;
    case K_LONG: snprintf(val, n, "%ld", *(const long *)src); break;
    case K_U64: snprintf(val, n, "%llu", (unsigned long long)*(const uint64_t *)src); break;
    case K_REAL: format_real(val, n, *(const double *)src); break;
    case K_BOOL: snprintf(val, n, "%s", *(const bool *)src ? "true" : "false"); break;
    case K_ENUM: {
        int v = *(const int *)src;
        snprintf(val, n, "%s", (v >= 0 && v < f->n_names) ? f->names[v] : "?");
        break;
    }
    case K_STR: yaml_quote(val, n, src); break;
    case K_KRANGE: {
        const int *k = (const int *)src;
        if (k[0] == 0 && k[1] == 0) snprintf(val, n, "\"\"");
        else snprintf(val, n, "\"%d:%d\"", k[0], k[1]);
        break;
    }
    }
}

char *config_to_yaml(const DfmConfig *c) {
    size_t cap = 16384, used = 0;
    char *out = malloc(cap);
    DfmConfig *def = malloc(sizeof *def);
    if (!out || !def) {
        free(out);
        free(def);
        return NULL;
    }
    config_defaults(def);
    out[0] = '\0';
    Field FIELDS[N_FIELDS];
    field_table(FIELDS);
    for (int si = 0; si < N_SECTIONS; si++) {
        used += (size_t)snprintf(out + used, cap - used, "%s:\n", SECTIONS[si]);
        for (int fi = 0; fi < N_FIELDS; fi++) {
            const Field *f = &FIELDS[fi];
            if (strcmp(f->section, SECTIONS[si])) continue;
            char val[DFM_CFG_STR * 5 + 8], dval[DFM_CFG_STR * 5 + 8];
            format_field(val, sizeof val, f, c);
            if (f->quiet_default) {
                format_field(dval, sizeof dval, f, def);
                if (!strcmp(val, dval)) continue;
            }
            if (used + strlen(val) + 64 > cap) {
                cap *= 2;
                char *nb = realloc(out, cap);
                if (!nb) {
                    free(out);
                    free(def);
                    return NULL;
                }
                out = nb;
            }
            used += (size_t)snprintf(out + used, cap - used, "  %s: %s\n", f->key, val);
        }
    }
    free(def);
    return out;
}
