// Datasets: discovery, parallel loading, operator precompute, pairs (see dataset.h).
#include "train/dataset.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "geom/mesh_io.h"
#include "geom/shape_prepare.h"
#include "geom/vts_io.h"
#include "train/fsutil.h"
#include "train/pairs_file.h"

static int cmp_shape_name(const void *a, const void *b) { return strcmp(((const Shape *)a)->name, ((const Shape *)b)->name); }

// Name without a known mesh extension, or -1 when path is not a mesh file.
static int mesh_stem(const char *file, char *stem, size_t n) {
    if (mesh_format_from_path(file) == MESH_FORMAT_UNKNOWN) return -1;
    const char *dot = strrchr(file, '.');
    size_t l = (size_t)(dot - file);
    if (l == 0 || l >= n) return -1;
    memcpy(stem, file, l);
    stem[l] = '\0';
    return 0;
}

int dataset_find(const Dataset *ds, const char *name) {
    for (int i = 0; i < ds->n; i++)
        if (!strcmp(ds->shapes[i].name, name)) return i;
    return -1;
}

// Reads a names list; each name must be a shape. Outputs *idx (n) malloc'd.
static int read_list(const Dataset *ds, const char *path, int **idx, int *n, DfmError *err) {
    size_t len;
    char *text = fs_read_all(path, &len, err);
    if (!text) return -1;
    int cap = 64, cnt = 0;
    int *out = malloc((size_t)cap * sizeof *out);
    int line = 0, rc = 0, n_repeated = 0, first_repeat = 0;
    char *save = NULL;
    for (char *p = text; p && !rc; p = save) {
        char *nl = strchr(p, '\n');
        save = nl ? nl + 1 : NULL;
        if (nl) *nl = '\0';
        line++;
        char *h = strchr(p, '#');
        if (h) *h = '\0';
        while (*p && isspace((unsigned char)*p)) p++;
        char *e = p + strlen(p);
        while (e > p && isspace((unsigned char)e[-1])) *--e = '\0';
        if (!*p) continue;
        char stem[DATASET_NAME_MAX];
        const char *name = p;
        if (mesh_stem(p, stem, sizeof stem) == 0) name = stem;  // "x.off" accepted as "x"
        int i = dataset_find(ds, name);
        if (i < 0) {
            rc = dfm_error_set(err, "%s:%d: no mesh named '%s' in %s (expected off/%s.off, .obj or .ply)", path, line,
                               name, ds->dir, name);
            break;
        }
        if (!out) {
            rc = dfm_error_set(err, "%s: out of memory", path);
            break;
        }
        bool seen = false;
        for (int q = 0; q < cnt && !seen; q++) seen = out[q] == i;
        if (seen) {  // listed twice: once is what the list means (twice would pair the shape with itself)
            if (!n_repeated++) first_repeat = line;
            continue;
        }
        if (cnt == cap) {
            cap *= 2;
            int *no = realloc(out, (size_t)cap * sizeof *no);
            if (!no) {
                rc = dfm_error_set(err, "%s: out of memory", path);
                break;
            }
            out = no;
        }
        out[cnt++] = i;
    }
    free(text);
    if (!rc && cnt == 0) rc = dfm_error_set(err, "%s: the list names no shape", path);
    if (!rc && n_repeated)
        fprintf(stderr, "warning: %s:%d: %d name(s) listed again (first on this line), counted once\n", path,
                first_repeat, n_repeated);
    if (rc) {
        free(out);
        return -1;
    }
    *idx = out;
    *n = cnt;
    return 0;
}

int dataset_open(Dataset *ds, const char *dir, const char *train_list, const char *test_list, DfmError *err) {
    memset(ds, 0, sizeof *ds);
    if (!fs_is_dir(dir))
        return dfm_error_set(err, "dataset '%s': %s. " DATASET_LAYOUT_HELP, dir,
                             fs_is_file(dir) ? "is a file, not a directory" : "no such directory");
    snprintf(ds->dir, sizeof ds->dir, "%s", dir);
    char mesh_dir[4096];
    if (fs_join(mesh_dir, sizeof mesh_dir, dir, "off")) return dfm_error_set(err, "dataset '%s': path too long", dir);
    if (!fs_is_dir(mesh_dir)) snprintf(mesh_dir, sizeof mesh_dir, "%s", dir);
    DIR *d = opendir(mesh_dir);
    if (!d) return dfm_error_set(err, "dataset '%s': cannot list %s (%s)", dir, mesh_dir, strerror(errno));
    int cap = 128;
    ds->shapes = calloc((size_t)cap, sizeof *ds->shapes);
    int rc = 0;
    struct dirent *de;
    while (ds->shapes && (de = readdir(d)) != NULL) {
        char stem[DATASET_NAME_MAX];
        if (de->d_name[0] == '.' || mesh_stem(de->d_name, stem, sizeof stem)) continue;
        if (ds->n == cap) {
            cap *= 2;
            Shape *ns = realloc(ds->shapes, (size_t)cap * sizeof *ns);
            if (!ns) {
                rc = dfm_error_set(err, "dataset '%s': out of memory", dir);
                break;
            }
            ds->shapes = ns;
            memset(ds->shapes + ds->n, 0, (size_t)(cap - ds->n) * sizeof *ns);
        }
        Shape *s = &ds->shapes[ds->n++];
        snprintf(s->name, sizeof s->name, "%s", stem);
        if (fs_join(s->path, sizeof s->path, mesh_dir, de->d_name)) {
            rc = dfm_error_set(err, "dataset '%s': path too long", dir);
            break;
        }
    }
    closedir(d);
    if (!ds->shapes && !rc) rc = dfm_error_set(err, "dataset '%s': out of memory", dir);
    if (!rc && ds->n == 0)
        rc = dfm_error_set(err, "dataset '%s': no .off, .obj or .ply meshes in %s. " DATASET_LAYOUT_HELP, dir, mesh_dir);
    if (rc) {
        dataset_free(ds, NULL);
        return -1;
    }
    qsort(ds->shapes, (size_t)ds->n, sizeof *ds->shapes, cmp_shape_name);
    for (int i = 1; i < ds->n; i++)
        if (!strcmp(ds->shapes[i].name, ds->shapes[i - 1].name)) {
            dfm_error_set(err, "dataset '%s': two meshes named '%s' (%s and %s); keep one", dir, ds->shapes[i].name,
                          ds->shapes[i - 1].path, ds->shapes[i].path);
            dataset_free(ds, NULL);
            return -1;
        }
    for (int i = 0; i < ds->n; i++) {
        Shape *s = &ds->shapes[i];
        char rel[DATASET_NAME_MAX + 16];
        snprintf(rel, sizeof rel, "corres/%s.vts", s->name);
        // Anything at the path counts (a FIFO or directory there is then reported by vts_read
        // rather than silently taken for "no ground truth").
        if (fs_join(s->gt_path, sizeof s->gt_path, dir, rel) || !fs_exists(s->gt_path)) s->gt_path[0] = '\0';
        snprintf(rel, sizeof rel, "corres/%s.sym.vts", s->name);
        if (fs_join(s->sym_path, sizeof s->sym_path, dir, rel) || !fs_exists(s->sym_path)) s->sym_path[0] = '\0';
    }
    // Split lists.
    char lp[4096];
    bool have_train = train_list && *train_list && !fs_join(lp, sizeof lp, dir, train_list) && fs_is_file(lp);
    if (have_train && read_list(ds, lp, &ds->train, &ds->n_train, err)) {
        dataset_free(ds, NULL);
        return -1;
    }
    bool have_test = test_list && *test_list && !fs_join(lp, sizeof lp, dir, test_list) && fs_is_file(lp);
    if (have_test && read_list(ds, lp, &ds->test, &ds->n_test, err)) {
        dataset_free(ds, NULL);
        return -1;
    }
    ds->has_lists = have_train || have_test;
    for (int split = 0; split < 2; split++) {
        int **idx = split ? &ds->test : &ds->train;
        int *n = split ? &ds->n_test : &ds->n_train;
        if (*idx) continue;
        *idx = malloc((size_t)ds->n * sizeof **idx);
        if (!*idx) {
            dataset_free(ds, NULL);
            return dfm_error_set(err, "dataset '%s': out of memory", dir);
        }
        for (int i = 0; i < ds->n; i++) (*idx)[i] = i;
        *n = ds->n;
    }
    return 0;
}

// A dataset of n loose shapes (no directory, no split files): every shape is both a training
// and a test shape, in the given order. Returns 0 or -1 with err (ds freed).
static int dataset_alloc_loose(Dataset *ds, int n, DfmError *err) {
    snprintf(ds->dir, sizeof ds->dir, ".");
    ds->shapes = calloc((size_t)n, sizeof *ds->shapes);
    ds->train = malloc((size_t)n * sizeof *ds->train);
    ds->test = malloc((size_t)n * sizeof *ds->test);
    if (!ds->shapes || !ds->train || !ds->test) {
        dataset_free(ds, NULL);
        return dfm_error_set(err, "dataset: out of memory");
    }
    ds->n = ds->n_train = ds->n_test = n;
    for (int i = 0; i < n; i++) ds->train[i] = ds->test[i] = i;
    return 0;
}

int dataset_from_files(Dataset *ds, const char *const *paths, int n, DfmError *err) {
    memset(ds, 0, sizeof *ds);
    if (n < 1) return dfm_error_set(err, "dataset_from_files: no mesh files given");
    if (dataset_alloc_loose(ds, n, err)) return -1;
    for (int i = 0; i < n; i++) {
        Shape *s = &ds->shapes[i];
        struct stat st;
        const char *base = strrchr(paths[i], '/');
        base = base ? base + 1 : paths[i];
        int rc = 0;
        if (mesh_stem(base, s->name, sizeof s->name))
            rc = dfm_error_set(err, "'%s': not a mesh file name (expected .off, .obj or .ply, name shorter than %d)",
                               paths[i], DATASET_NAME_MAX);
        else if (stat(paths[i], &st) != 0)  // something not a regular file is named when it is read
            rc = dfm_error_set(err, "%s: cannot open: %s", paths[i], strerror(errno));
        else if (snprintf(s->path, sizeof s->path, "%s", paths[i]) >= (int)sizeof s->path)
            rc = dfm_error_set(err, "%s: path too long", paths[i]);
        if (rc) {
            dataset_free(ds, NULL);
            return -1;
        }
    }
    return 0;
}

int dataset_from_meshes(Dataset *ds, const Mesh *const *meshes, const char *const *names, int n, DfmError *err) {
    memset(ds, 0, sizeof *ds);
    if (n < 1) return dfm_error_set(err, "dataset_from_meshes: no meshes given");
    if (dataset_alloc_loose(ds, n, err)) return -1;
    for (int i = 0; i < n; i++) {
        Shape *s = &ds->shapes[i];
        snprintf(s->name, sizeof s->name, "%s", names[i]);
        snprintf(s->path, sizeof s->path, "%s", names[i]);
        if (geom_shape_from_mesh(&s->mesh, &s->norm, meshes[i], names[i], err)) {
            dataset_free(ds, NULL);
            return -1;
        }
        s->loaded = true;
    }
    return 0;
}

void dataset_free(Dataset *ds, const OpsProvider *ops) {
    for (int i = 0; ds->shapes && i < ds->n; i++) {
        Shape *s = &ds->shapes[i];
        mesh_free(&s->mesh);
        free(s->gt);
        free(s->sym);
        if (s->has_ops && ops && ops->release) ops->release(ops->ctx, &s->ops);
    }
    free(ds->shapes);
    free(ds->train);
    free(ds->test);
    free(ds->val);
    memset(ds, 0, sizeof *ds);
}

static int load_one(Shape *s, bool need_gt, DfmError *err) {
    if (geom_shape_read(&s->mesh, &s->norm, s->path, err)) return -1;
    if (s->gt_path[0]) {
        if (vts_read(s->gt_path, s->mesh.nv, &s->gt, &s->n_gt, err)) {
            mesh_free(&s->mesh);
            return -1;
        }
    } else if (need_gt) {
        mesh_free(&s->mesh);
        return dfm_error_set(err, "shape '%s': no ground truth (expected corres/%s.vts beside off/); supervised "
                                  "training and evaluation need it", s->name, s->name);
    }
    if (s->gt && s->sym_path[0]) {
        int rc = vts_read(s->sym_path, s->mesh.nv, &s->sym, &s->n_sym, err);
        if (!rc && s->n_sym != s->n_gt)
            rc = dfm_error_set(err, "%s: %d lines, but %s has %d: line i of both is template point i; fix or "
                                    "remove the .sym.vts file", s->sym_path, s->n_sym, s->gt_path, s->n_gt);
        if (rc) {
            free(s->gt), free(s->sym);
            s->gt = s->sym = NULL;
            s->n_gt = s->n_sym = 0;
            mesh_free(&s->mesh);
            return -1;
        }
    }
    s->loaded = true;
    return 0;
}

// Line i of every .vts of a dataset names template point i, so all ground-truth files of the
// loaded shapes must have the same length (a shorter one would silently cut every pair it is in).
static int check_gt_lengths(const Dataset *ds, DfmError *err) {
    const Shape *ref = NULL;
    for (int i = 0; i < ds->n; i++) {
        const Shape *s = &ds->shapes[i];
        if (!s->loaded || !s->gt) continue;
        if (!ref) {
            ref = s;
        } else if (s->n_gt != ref->n_gt) {
            return dfm_error_set(err, "%s has %d ids but %s has %d: line i of every .vts of a dataset names template "
                                      "point i, so they must have the same length; fix or remove the wrong file",
                                 s->n_gt < ref->n_gt ? s->gt_path : ref->gt_path, s->n_gt < ref->n_gt ? s->n_gt : ref->n_gt,
                                 s->n_gt < ref->n_gt ? ref->gt_path : s->gt_path, s->n_gt < ref->n_gt ? ref->n_gt : s->n_gt);
        }
    }
    return 0;
}

// The distinct entries of which (n) that satisfy `todo`, in order. Outputs *out (malloc'd).
static int unique_todo(const Dataset *ds, const int *which, int n, bool (*todo)(const Shape *), int **out) {
    int *u = malloc((size_t)(n > 0 ? n : 1) * sizeof *u);
    if (!u) return -1;
    int m = 0;
    for (int t = 0; t < n; t++) {
        bool seen = false;
        for (int q = 0; q < m && !seen; q++) seen = u[q] == which[t];
        if (!seen && todo(&ds->shapes[which[t]])) u[m++] = which[t];
    }
    *out = u;
    return m;
}

static bool needs_load(const Shape *s) { return !s->loaded; }
static bool needs_ops(const Shape *s) { return !s->has_ops; }

int dataset_load(Dataset *ds, const int *which, int n, bool need_gt, DfmError *err) {
    for (int t = 0; t < n; t++) {
        const Shape *s = &ds->shapes[which[t]];
        if (need_gt && !s->gt_path[0])
            return dfm_error_set(err, "shape '%s': no ground truth (expected %s/corres/%s.vts); supervised training "
                                      "and evaluation need it", s->name, ds->dir, s->name);
    }
    int *u;
    int m = unique_todo(ds, which, n, needs_load, &u);
    DfmError *errs = m >= 0 ? calloc((size_t)(m > 0 ? m : 1), sizeof *errs) : NULL;
    if (!errs) {
        if (m >= 0) free(u);
        return dfm_error_set(err, "dataset: out of memory");
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (int t = 0; t < m; t++) load_one(&ds->shapes[u[t]], need_gt, &errs[t]);
    int rc = 0;
    for (int t = 0; t < m && !rc; t++)
        if (errs[t].failed) rc = dfm_error_set(err, "%s", errs[t].msg);
    free(errs);
    free(u);
    if (rc) return rc;
    return check_gt_lengths(ds, err);
}

int dataset_precompute(Dataset *ds, const int *which, int n, int k, const OpsProvider *ops, bool keep,
                       FILE *progress_out, DfmError *err) {
    int *u;
    int m = unique_todo(ds, which, n, needs_ops, &u);
    DfmError *errs = m >= 0 ? calloc((size_t)(m > 0 ? m : 1), sizeof *errs) : NULL;
    if (!errs) {
        if (m >= 0) free(u);
        return dfm_error_set(err, "dataset: out of memory");
    }
    Progress prog;
    if (progress_out) progress_init(&prog, progress_out, "operators", "mesh", m, 0, 10, -1);
    int done = 0;
#pragma omp parallel for schedule(dynamic, 1)
    for (int t = 0; t < m; t++) {
        Shape *s = &ds->shapes[u[t]];
        Operators o;
        memset(&o, 0, sizeof o);
        if (!s->loaded) {
            dfm_error_set(&errs[t], "shape '%s': mesh not loaded before operators (internal)", s->name);
        } else if (ops->get(ops->ctx, s, k, &o, &errs[t]) == 0) {
            if (keep) {
                s->ops = o;
                s->has_ops = true;
            } else {
                ops->release(ops->ctx, &o);
            }
        }
#pragma omp critical(dataset_progress)
        {
            done++;
            if (progress_out) progress_update(&prog, done, NULL);
        }
    }
    if (progress_out) progress_finish(&prog, NULL);
    int rc = 0;
    for (int t = 0; t < m && !rc; t++)
        if (errs[t].failed) rc = dfm_error_set(err, "%s", errs[t].msg);
    free(errs);
    free(u);
    return rc;
}

int dataset_shape_ops(const Dataset *ds, int i, int k, const OpsProvider *ops, Operators *out, bool *owned,
                      DfmError *err) {
    const Shape *s = &ds->shapes[i];
    if (s->has_ops) {
        *out = s->ops;
        *owned = false;
        return 0;
    }
    *owned = true;
    return ops->get(ops->ctx, s, k, out, err);
}

int dataset_train_pairs(const Dataset *ds, Rng *rng, int **pairs, int *n, DfmError *err) {
    int m = ds->n_train;
    if (m < 2) return dfm_error_set(err, "dataset '%s': %d training shape(s); training needs at least 2", ds->dir, m);
    long cnt = (long)m * (m - 1);
    int *p = malloc((size_t)cnt * 2 * sizeof *p);
    int *order = malloc((size_t)cnt * sizeof *order);
    if (!p || !order) {
        free(p);
        free(order);
        return dfm_error_set(err, "dataset: out of memory");
    }
    int *tmp = malloc((size_t)cnt * 2 * sizeof *tmp);
    if (!tmp) {
        free(p);
        free(order);
        return dfm_error_set(err, "dataset: out of memory");
    }
    long c = 0;
    for (int a = 0; a < m; a++)
        for (int b = 0; b < m; b++)
            if (a != b) {
                tmp[2 * c] = ds->train[a];
                tmp[2 * c + 1] = ds->train[b];
                c++;
            }
    for (long q = 0; q < cnt; q++) order[q] = (int)q;
    rng_shuffle_int(rng, order, (int)cnt);
    for (long q = 0; q < cnt; q++) {
        p[2 * q] = tmp[2 * order[q]];
        p[2 * q + 1] = tmp[2 * order[q] + 1];
    }
    free(tmp);
    free(order);
    *pairs = p;
    *n = (int)cnt;
    return 0;
}

int dataset_split_validation(Dataset *ds, const char *val_list, int val_last, DfmError *err) {
    free(ds->val);
    ds->val = NULL;
    ds->n_val = 0;
    if (val_list && *val_list && val_last > 0)
        return dfm_error_set(err, "dataset '%s': validation shapes given twice (list %s and the last %d); keep one",
                             ds->dir, val_list, val_last);
    int *val = NULL, n_val = 0;
    char lp[4096];
    if (val_list && *val_list) {
        if (fs_join(lp, sizeof lp, ds->dir, val_list)) return dfm_error_set(err, "dataset '%s': path too long", ds->dir);
        if (read_list(ds, lp, &val, &n_val, err)) return -1;
        for (int v = 0; v < n_val; v++) {
            bool in_train = false;
            for (int t = 0; t < ds->n_train && !in_train; t++) in_train = ds->train[t] == val[v];
            if (!in_train) {
                int bad = val[v];
                free(val);
                return dfm_error_set(err, "%s: shape '%s' is not a training shape; validation shapes are taken out of "
                                          "the training list", lp, ds->shapes[bad].name);
            }
        }
    } else if (val_last > 0) {
        n_val = val_last;
        val = malloc(sizeof(int) * (size_t)n_val);
        if (!val) return dfm_error_set(err, "dataset: out of memory");
        if (n_val < ds->n_train) memcpy(val, ds->train + ds->n_train - n_val, sizeof(int) * (size_t)n_val);
    } else {
        return 0;
    }
    if (ds->n_train - n_val < 2) {
        free(val);
        return dfm_error_set(err, "dataset '%s': %d validation shapes of %d training shapes leave fewer than 2 to "
                                  "train on; hold out fewer", ds->dir, n_val, ds->n_train);
    }
    int m = 0;
    for (int t = 0; t < ds->n_train; t++) {
        bool is_val = false;
        for (int v = 0; v < n_val && !is_val; v++) is_val = val[v] == ds->train[t];
        if (!is_val) ds->train[m++] = ds->train[t];
    }
    ds->n_train = m;
    ds->val = val;
    ds->n_val = n_val;
    return 0;
}

static int cmp_pair_by_tgt_src(const void *a, const void *b) {
    const int *x = a, *y = b;
    if (x[1] != y[1]) return x[1] < y[1] ? -1 : 1;
    return (x[0] > y[0]) - (x[0] < y[0]);
}

int dataset_val_pairs(const Dataset *ds, int cap, uint64_t seed, int **pairs, int *n, DfmError *err) {
    int m = ds->n_val;
    if (m < 2)
        return dfm_error_set(err, "dataset '%s': %d validation shape(s); validation pairs need at least 2", ds->dir, m);
    int cnt = m * (m - 1) / 2;
    int *p = malloc((size_t)cnt * 2 * sizeof *p);
    if (!p) return dfm_error_set(err, "dataset: out of memory");
    int c = 0;
    for (int a = 0; a < m; a++)
        for (int b = a + 1; b < m; b++) {
            p[2 * c] = ds->val[a];
            p[2 * c + 1] = ds->val[b];
            c++;
        }
    if (cap > 0 && cap < cnt) {
        // A seeded choice of cap pairs: the first cap of a partial Fisher–Yates shuffle.
        Rng r;
        rng_seed(&r, seed * 0x94D049BB133111EBULL + 0x5A17);
        for (int q = 0; q < cap; q++) {
            int j = q + (int)rng_below(&r, (uint64_t)(cnt - q));
            int t0 = p[2 * q], t1 = p[2 * q + 1];
            p[2 * q] = p[2 * j], p[2 * q + 1] = p[2 * j + 1];
            p[2 * j] = t0, p[2 * j + 1] = t1;
        }
        cnt = cap;
    }
    qsort(p, (size_t)cnt, 2 * sizeof *p, cmp_pair_by_tgt_src);
    *pairs = p;
    *n = cnt;
    return 0;
}

int dataset_test_pairs(const Dataset *ds, int **pairs, int *n, DfmError *err) {
    int m = ds->n_test;
    if (m < 2) return dfm_error_set(err, "dataset '%s': %d test shape(s); pairs need at least 2", ds->dir, m);
    int cnt = m * (m - 1) / 2;
    int *p = malloc((size_t)cnt * 2 * sizeof *p);
    if (!p) return dfm_error_set(err, "dataset: out of memory");
    int c = 0;
    for (int a = 0; a < m; a++)
        for (int b = a + 1; b < m; b++) {
            p[2 * c] = ds->test[a];
            p[2 * c + 1] = ds->test[b];
            c++;
        }
    *pairs = p;
    *n = cnt;
    return 0;
}

static int find_shape(void *ctx, const char *name) { return dataset_find(ctx, name); }

int dataset_read_pairs(const Dataset *ds, const char *path, int **pairs, int *n, DfmError *err) {
    size_t len;
    char *text = fs_read_all(path, &len, err);
    if (!text) return -1;
    PairsReport rep;
    int rc = pairs_parse(text, len, path, find_shape, (void *)ds, ds->dir, pairs, n, &rep, err);
    free(text);
    if (rc) return -1;
    if (rep.n_self)
        fprintf(stderr, "warning: %s:%d: %d self-pair(s) (a shape with itself; first on this line) skipped: their "
                        "error is 0 and would only lower the mean\n", path, rep.first_self_line, rep.n_self);
    if (rep.n_repeated)
        fprintf(stderr, "warning: %s:%d: %d repeated pair(s) (first on this line, repeating line %d) counted once\n",
                path, rep.first_repeat_line, rep.n_repeated, rep.first_repeat_of);
    return 0;
}
