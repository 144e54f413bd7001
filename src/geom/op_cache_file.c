// The operator cache's file format (layout in op_cache.h): a safetensors file (core/safetensors.h,
// the checkpoints' container) with the request in its metadata; writing, and reading with every
// check. Separate from the caching policy (op_cache.c) so the reader can be fuzzed alone.
#include "geom/op_cache.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/atomic_file.h"
#include "core/csr.h"
#include "core/input_file.h"
#include "core/safetensors.h"
#include "geom/sparse.h"

#define FORMAT_NAME "dfm operators"
#define OLD_MAGIC "DFMOPS\r\n"  // the format of version 1 (a binary header), no longer read

// Frees what the reader allocated and zeroes out (geom_operators_free without linking the
// operator builder).
static void free_read(Operators *o) {
    free(o->mass);
    free(o->evals);
    free(o->evecs);
    free(o->frames);
    sparse_free(&o->L);
    sparse_free(&o->gradX);
    sparse_free(&o->gradY);
    memset(o, 0, sizeof *o);
}

// ---- the tensors, in file order ----

typedef struct Array {
    const char *name;
    StDtype dtype;
    int ndim;
    int64_t shape[2];
    void **data;  // where the array lives in an Operators
} Array;

// The 14 arrays of o (n_arrays = 14), with the shapes o's counts give.
enum { N_ARRAYS = 14 };
static void arrays_of(Operators *o, Array *a) {
    int64_t v = o->nv, k = o->k;
    int n = 0;
    a[n++] = (Array){"area", ST_F64, 1, {1, 0}, NULL};  // a scalar: data set by the caller
    a[n++] = (Array){"mass", ST_F64, 1, {v, 0}, (void **)&o->mass};
    a[n++] = (Array){"L.rowptr", ST_I32, 1, {v + 1, 0}, (void **)&o->L.rowptr};
    a[n++] = (Array){"L.colind", ST_I32, 1, {o->L.nnz, 0}, (void **)&o->L.colind};
    a[n++] = (Array){"L.val", ST_F64, 1, {o->L.nnz, 0}, (void **)&o->L.val};
    a[n++] = (Array){"evals", ST_F64, 1, {k, 0}, (void **)&o->evals};
    a[n++] = (Array){"evecs", ST_F64, 2, {v, k}, (void **)&o->evecs};
    a[n++] = (Array){"frames", ST_F64, 2, {v, 9}, (void **)&o->frames};
    SparseD *g[2] = {&o->gradX, &o->gradY};
    const char *gn[2][3] = {{"gradX.rowptr", "gradX.colind", "gradX.val"}, {"gradY.rowptr", "gradY.colind", "gradY.val"}};
    for (int i = 0; i < 2; i++) {
        a[n++] = (Array){gn[i][0], ST_I32, 1, {v + 1, 0}, (void **)&g[i]->rowptr};
        a[n++] = (Array){gn[i][1], ST_I32, 1, {g[i]->nnz, 0}, (void **)&g[i]->colind};
        a[n++] = (Array){gn[i][2], ST_F64, 1, {g[i]->nnz, 0}, (void **)&g[i]->val};
    }
}

int op_cache_write_file(const char *path, uint64_t key, int nf, int normalized, const Operators *ops, DfmError *err) {
    Operators view = *ops;  // arrays_of takes the addresses of its members
    Array a[N_ARRAYS];
    arrays_of(&view, a);
    StWriter w;
    st_writer_init(&w);
    for (int i = 0; i < N_ARRAYS; i++)
        st_writer_add(&w, a[i].name, a[i].dtype, a[i].ndim, a[i].shape, i == 0 ? (const void *)&ops->area : *a[i].data);
    char buf[64];
    st_writer_meta(&w, "format", FORMAT_NAME);
    snprintf(buf, sizeof buf, "%u", OP_CACHE_FORMAT_VERSION);
    st_writer_meta(&w, "format_version", buf);
    snprintf(buf, sizeof buf, "%016" PRIx64, key);
    st_writer_meta(&w, "key", buf);
    snprintf(buf, sizeof buf, "%d", ops->nv);
    st_writer_meta(&w, "nv", buf);
    snprintf(buf, sizeof buf, "%d", nf);
    st_writer_meta(&w, "nf", buf);
    snprintf(buf, sizeof buf, "%d", ops->k);
    st_writer_meta(&w, "k", buf);
    st_writer_meta(&w, "normalized", normalized ? "1" : "0");
    size_t size = 0;
    uint8_t *bytes = w.oom ? NULL : st_writer_serialize(&w, &size);  // adds the dfm.checksum entry
    st_writer_free(&w);
    if (!bytes) return dfm_error_set(err, "%s: out of memory while serialising the operators", path);
    // Concurrent runs may write the same cache file: the atomic file's unique temporary
    // name keeps their writes apart, and the last rename wins with a complete file.
    AtomicFile af;
    int rc = atomic_file_open(&af, path, "wb", err);
    if (!rc && fwrite(bytes, 1, size, af.f) != size) {
        atomic_file_abort(&af);  // keeps errno from the failed fwrite
        rc = dfm_error_set(err, "%s: write failed: %s", path, strerror(errno));
    } else if (!rc) {
        rc = atomic_file_commit(&af, err);
    }
    free(bytes);
    return rc;
}

// A metadata value as a non-negative integer; -1 when absent or not one.
static int64_t meta_int(const StFile *f, const char *key) {
    const char *s = st_meta_get(f, key);
    if (!s || !*s || strlen(s) > 18) return -1;
    int64_t v = 0;
    for (; *s; s++) {
        if (*s < '0' || *s > '9') return -1;
        v = 10 * v + (*s - '0');
    }
    return v;
}

// The checks of the request and the copy into out, on a parsed file.
static int from_parsed(const StFile *f, const char *path, uint64_t key, int nv, int nf, int k, Operators *out,
                       DfmError *err) {
    const char *fmt = st_meta_get(f, "format");
    if (!fmt || strcmp(fmt, FORMAT_NAME))
        return dfm_error_set(err, "%s: not a dfm operator cache file (metadata format = '%.40s')", path, fmt ? fmt : "");
    if (!f->checksum_verified) return dfm_error_set(err, "%s: no %s entry (not written by dfm)", path, ST_CHECKSUM_KEY);
    int64_t version = meta_int(f, "format_version");
    if (version != OP_CACHE_FORMAT_VERSION)
        return dfm_error_set(err, "%s: format version %lld, this dfm reads version %u", path, (long long)version,
                             OP_CACHE_FORMAT_VERSION);
    char want_key[17];
    snprintf(want_key, sizeof want_key, "%016" PRIx64, key);
    const char *fkey = st_meta_get(f, "key");
    if (!fkey || strcmp(fkey, want_key))
        return dfm_error_set(err, "%s: key %.16s differs from the requested %s (wrong file)", path, fkey ? fkey : "-",
                             want_key);
    int64_t fnv = meta_int(f, "nv"), fnf = meta_int(f, "nf"), fk = meta_int(f, "k");
    if (fnv != nv || fnf != nf || fk != k)
        return dfm_error_set(err, "%s: holds V=%lld F=%lld K=%lld, requested V=%d F=%d K=%d", path, (long long)fnv,
                             (long long)fnf, (long long)fk, nv, nf, k);
    // The non-zero counts from the column arrays; every shape then follows from V, K and them.
    const char *cols[3] = {"L.colind", "gradX.colind", "gradY.colind"};
    int64_t nnz[3];
    for (int m = 0; m < 3; m++) {
        const StTensor *t = st_find(f, cols[m]);
        nnz[m] = t && t->ndim == 1 ? t->shape[0] : -1;
        if (nnz[m] < 0 || nnz[m] > (int64_t)nv * nv || nnz[m] > INT32_MAX)
            return dfm_error_set(err, "%s: tensor %s missing or of an implausible size", path, cols[m]);
    }
    if (f->n_tensors != N_ARRAYS)
        return dfm_error_set(err, "%s: %d tensors, an operator cache file has %d", path, f->n_tensors, N_ARRAYS);
    out->nv = nv;
    out->k = k;
    SparseD *mats[3] = {&out->L, &out->gradX, &out->gradY};
    for (int m = 0; m < 3; m++) {
        mats[m]->rows = mats[m]->cols = nv;
        mats[m]->nnz = (int)nnz[m];
    }
    Array a[N_ARRAYS];
    arrays_of(out, a);
    for (int i = 0; i < N_ARRAYS; i++) {
        const StTensor *t = st_find(f, a[i].name);
        bool ok = t && t->dtype == a[i].dtype && t->ndim == a[i].ndim;
        for (int d = 0; ok && d < a[i].ndim; d++) ok = t->shape[d] == a[i].shape[d];
        if (!ok) {
            if (!t) return dfm_error_set(err, "%s: tensor %s is missing", path, a[i].name);
            return dfm_error_set(err, "%s: tensor %s is %s with %d dims (%lld, ...), expected %s (%lld, ...)", path,
                                 a[i].name, st_dtype_name(t->dtype), t->ndim, (long long)(t->ndim ? t->shape[0] : 0),
                                 st_dtype_name(a[i].dtype), (long long)a[i].shape[0]);
        }
        size_t bytes = t->end - t->begin;
        if (i == 0) {
            memcpy(&out->area, st_tensor_data(f, t), sizeof out->area);
            continue;
        }
        *a[i].data = malloc(bytes ? bytes : 1);
        if (!*a[i].data) return dfm_error_set(err, "%s: out of memory", path);
        if (bytes) memcpy(*a[i].data, st_tensor_data(f, t), bytes);
    }
    const char *names[3] = {"L", "gradX", "gradY"};
    for (int m = 0; m < 3; m++) {
        DfmError why = {0};
        if (csr_check_structure(nv, nv, mats[m]->nnz, mats[m]->rowptr, mats[m]->colind, true, names[m], &why))
            return dfm_error_set(err, "%s: malformed sparse matrix arrays: %s", path, why.msg);
    }
    return 0;
}

// The safetensors reader names files "checkpoint <path>"; the cache says what it is itself.
static void drop_checkpoint_word(DfmError *err) {
    static const char word[] = "checkpoint ";
    if (!strncmp(err->msg, word, sizeof word - 1))
        memmove(err->msg, err->msg + sizeof word - 1, strlen(err->msg) - (sizeof word - 1) + 1);
}

// The reader on bytes, parsed by st_parse (copy = true) or st_parse_owned (bytes then belong to
// it: a file read whole is not copied again).
static int read_bytes(uint8_t *bytes, size_t size, bool copy, const char *path, uint64_t key, int nv, int nf, int k,
                      Operators *out, DfmError *err) {
    memset(out, 0, sizeof *out);
    if (size >= 8 && !memcmp(bytes, OLD_MAGIC, 8)) {
        if (!copy) free(bytes);
        return dfm_error_set(err, "%s: an operator cache file of the old format (version 1, before safetensors)", path);
    }
    StFile f;
    DfmError perr = {0};
    if (copy ? st_parse(&f, bytes, size, path, &perr) : st_parse_owned(&f, bytes, size, path, &perr)) {
        drop_checkpoint_word(&perr);
        return dfm_error_set(err, "%s", perr.msg);
    }
    int rc = from_parsed(&f, path, key, nv, nf, k, out, err);
    st_free(&f);
    if (rc) free_read(out);
    return rc;
}

int op_cache_read_bytes(const uint8_t *bytes, size_t size, const char *path, uint64_t key, int nv, int nf, int k,
                        Operators *out, DfmError *err) {
    return read_bytes((uint8_t *)bytes, size, true, path, key, nv, nf, k, out, err);  // st_parse only reads them
}

int op_cache_read_file(const char *path, uint64_t key, int nv, int nf, int k, Operators *out, DfmError *err) {
    memset(out, 0, sizeof *out);
    size_t size = 0;
    char *bytes = input_file_read_all(path, "", 0, &size, err);
    if (!bytes) return -1;
    return read_bytes((uint8_t *)bytes, size, false, path, key, nv, nf, k, out, err);
}
