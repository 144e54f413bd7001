// safetensors reader/writer; see safetensors.h for the layout and what is validated.
// The JSON parser accepts exactly the subset the format uses (an object of objects,
// strings, arrays of non-negative integers) and rejects everything else with the byte
// offset of the problem; it never recurses deeper than three levels.
#include "core/safetensors.h"

#include "core/atomic_file.h"
#include "core/hash.h"
#include "core/input_file.h"

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *const DTYPE_NAMES[] = {"F32", "F64", "I32", "I64", "U64", "U8"};
static const size_t DTYPE_SIZES[] = {4, 8, 4, 8, 8, 1};
#define N_DTYPES 6
#define MAX_HEADER ((uint64_t)100 << 20)  // the format's own limit is 100 MB

const char *st_dtype_name(StDtype d) { return (unsigned)d < N_DTYPES ? DTYPE_NAMES[d] : "?"; }
size_t st_dtype_size(StDtype d) { return (unsigned)d < N_DTYPES ? DTYPE_SIZES[d] : 0; }

// The checksum: header hash seeds the data hash.
static uint64_t file_checksum(const void *header, size_t nh, const void *data, size_t nd) {
    return dfm_hash64(data, nd, dfm_hash64(header, nh, 0x64666d2e636b7074ULL));
}

size_t st_numel(const StTensor *t) {
    size_t n = 1;
    for (int d = 0; d < t->ndim; d++) n *= (size_t)t->shape[d];
    return n;
}

// ---------------------------------------------------------------- JSON subset

typedef struct Json {
    const char *s;
    size_t n, i;
    const char *name;  // file name for messages
    DfmError *err;
} Json;

static int jfail(Json *j, const char *what) {
    return dfm_error_set(j->err, "checkpoint %s: malformed header JSON at byte %zu of the header: %s", j->name, j->i,
                         what);
}

static void jws(Json *j) {
    while (j->i < j->n && (j->s[j->i] == ' ' || j->s[j->i] == '\t' || j->s[j->i] == '\n' || j->s[j->i] == '\r'))
        j->i++;
}

static int jexpect(Json *j, char c) {
    jws(j);
    if (j->i >= j->n || j->s[j->i] != c) {
        char what[48];
        snprintf(what, sizeof what, "expected '%c'", c);
        return jfail(j, what);
    }
    j->i++;
    return 0;
}

// Next non-space character without consuming it (0 at the end).
static char jpeek(Json *j) {
    jws(j);
    return j->i < j->n ? j->s[j->i] : 0;
}

static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static size_t utf8_put(char *o, uint32_t cp) {
    if (cp < 0x80) { o[0] = (char)cp; return 1; }
    if (cp < 0x800) { o[0] = (char)(0xC0 | (cp >> 6)); o[1] = (char)(0x80 | (cp & 0x3F)); return 2; }
    if (cp < 0x10000) {
        o[0] = (char)(0xE0 | (cp >> 12));
        o[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
        o[2] = (char)(0x80 | (cp & 0x3F));
        return 3;
    }
    o[0] = (char)(0xF0 | (cp >> 18));
    o[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
    o[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
    o[3] = (char)(0x80 | (cp & 0x3F));
    return 4;
}

static int read_u4(Json *j, uint32_t *out) {
    if (j->i + 4 > j->n) return jfail(j, "truncated \\u escape");
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) {
        int h = hexval(j->s[j->i + (size_t)k]);
        if (h < 0) return jfail(j, "bad hex digit in \\u escape");
        v = v * 16 + (uint32_t)h;
    }
    j->i += 4;
    *out = v;
    return 0;
}

// Parses a string; *out is malloc'd and NUL-terminated (embedded NULs rejected).
// *raw_begin is the offset of its first content byte in the header.
static int jstring(Json *j, char **out, size_t *raw_begin) {
    *out = NULL;
    if (jexpect(j, '"')) return -1;
    if (raw_begin) *raw_begin = j->i;
    size_t start = j->i;
    // Decoded text is never longer than the escaped text.
    size_t end = start;
    while (end < j->n && j->s[end] != '"') end += (j->s[end] == '\\') ? 2 : 1;
    if (end >= j->n) return jfail(j, "unterminated string");
    char *o = malloc(end - start + 1);
    if (!o) return dfm_error_set(j->err, "checkpoint %s: out of memory", j->name);
    size_t w = 0;
    while (j->s[j->i] != '"') {
        unsigned char c = (unsigned char)j->s[j->i];
        if (c < 0x20) { free(o); return jfail(j, "control character in string"); }
        if (c != '\\') { o[w++] = (char)c; j->i++; continue; }
        j->i++;
        char e = j->s[j->i++];
        switch (e) {
        case '"': o[w++] = '"'; break;
        case '\\': o[w++] = '\\'; break;
        case '/': o[w++] = '/'; break;
        case 'b': o[w++] = '\b'; break;
        case 'f': o[w++] = '\f'; break;
        case 'n': o[w++] = '\n'; break;
        case 'r': o[w++] = '\r'; break;
        case 't': o[w++] = '\t'; break;
        case 'u': {
            uint32_t cp;
            if (read_u4(j, &cp)) { free(o); return -1; }
            if (cp >= 0xD800 && cp < 0xDC00) {  // surrogate pair
                uint32_t lo;
                if (j->i + 2 > j->n || j->s[j->i] != '\\' || j->s[j->i + 1] != 'u') {
                    free(o);
                    return jfail(j, "unpaired surrogate");
                }
                j->i += 2;
                if (read_u4(j, &lo)) { free(o); return -1; }
                if (lo < 0xDC00 || lo >= 0xE000) { free(o); return jfail(j, "unpaired surrogate"); }
                cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
            } else if (cp >= 0xDC00 && cp < 0xE000) {
                free(o);
                return jfail(j, "unpaired surrogate");
            }
            if (cp == 0) { free(o); return jfail(j, "NUL in string"); }
            // \uXXXX is 6 escaped bytes for at most 3 decoded ones (4 for 12 bytes).
            w += utf8_put(o + w, cp);
            break;
        }
        default: free(o); return jfail(j, "bad escape in string");
        }
    }
    j->i++;  // closing quote
    o[w] = '\0';
    *out = o;
    return 0;
}

static int juint(Json *j, uint64_t *out) {
    jws(j);
    if (j->i >= j->n || j->s[j->i] < '0' || j->s[j->i] > '9') return jfail(j, "expected a non-negative integer");
    uint64_t v = 0;
    while (j->i < j->n && j->s[j->i] >= '0' && j->s[j->i] <= '9') {
        uint64_t d = (uint64_t)(j->s[j->i] - '0');
        if (v > (UINT64_MAX - d) / 10) return jfail(j, "integer too large");
        v = v * 10 + d;
        j->i++;
    }
    if (j->i < j->n && (j->s[j->i] == '.' || j->s[j->i] == 'e' || j->s[j->i] == 'E'))
        return jfail(j, "expected an integer, got a fraction");
    *out = v;
    return 0;
}

// [u, u, ...] with at most max entries.
static int juint_array(Json *j, uint64_t *vals, int max, int *count) {
    *count = 0;
    if (jexpect(j, '[')) return -1;
    if (jpeek(j) == ']') { j->i++; return 0; }
    for (;;) {
        if (*count >= max) return jfail(j, "array too long");
        if (juint(j, &vals[*count])) return -1;
        (*count)++;
        char c = jpeek(j);
        j->i++;
        if (c == ']') return 0;
        if (c != ',') { j->i--; return jfail(j, "expected ',' or ']'"); }
    }
}

// ---------------------------------------------------------------- reading

void st_free(StFile *f) {
    if (!f) return;
    for (int i = 0; i < f->n_tensors; i++) free(f->tensors[i].name);
    for (int i = 0; i < f->n_meta; i++) {
        free(f->meta[i].key);
        free(f->meta[i].value);
    }
    free(f->tensors);
    free(f->meta);
    free(f->bytes);
    memset(f, 0, sizeof *f);
}

static int parse_tensor(Json *j, StTensor *t) {
    if (jexpect(j, '{')) return -1;
    bool have_dtype = false, have_shape = false, have_off = false;
    for (;;) {
        char *key;
        if (jstring(j, &key, NULL)) return -1;
        if (jexpect(j, ':')) { free(key); return -1; }
        if (!strcmp(key, "dtype") && !have_dtype) {
            char *v;
            if (jstring(j, &v, NULL)) { free(key); return -1; }
            int d = -1;
            for (int k = 0; k < N_DTYPES; k++)
                if (!strcmp(v, DTYPE_NAMES[k])) d = k;
            if (d < 0) {
                dfm_error_set(j->err, "checkpoint %s: tensor '%.*s%s' has dtype '%.*s%s'; supported: F32, F64, I32, I64, "
                              "U64, U8", j->name, DFM_ECHO(t->name), DFM_ECHO(v));
                free(v);
                free(key);
                return -1;
            }
            free(v);
            t->dtype = (StDtype)d;
            have_dtype = true;
        } else if (!strcmp(key, "shape") && !have_shape) {
            uint64_t dims[ST_MAX_DIMS];
            int nd;
            if (juint_array(j, dims, ST_MAX_DIMS, &nd)) { free(key); return -1; }
            t->ndim = nd;
            for (int d = 0; d < nd; d++) {
                if (dims[d] > ((uint64_t)1 << 40)) { free(key); return jfail(j, "dimension too large"); }
                t->shape[d] = (int64_t)dims[d];
            }
            have_shape = true;
        } else if (!strcmp(key, "data_offsets") && !have_off) {
            uint64_t off[2];
            int no;
            if (juint_array(j, off, 2, &no)) { free(key); return -1; }
            if (no != 2) { free(key); return jfail(j, "data_offsets needs [begin, end]"); }
            t->begin = (size_t)off[0];
            t->end = (size_t)off[1];
            have_off = true;
        } else {
            dfm_error_set(j->err, "checkpoint %s: tensor '%.*s%s': unexpected or repeated key '%.*s%s' (allowed: dtype, "
                          "shape, data_offsets)", j->name, DFM_ECHO(t->name), DFM_ECHO(key));
            free(key);
            return -1;
        }
        free(key);
        char c = jpeek(j);
        j->i++;
        if (c == '}') break;
        if (c != ',') { j->i--; return jfail(j, "expected ',' or '}'"); }
    }
    if (!have_dtype || !have_shape || !have_off)
        return dfm_error_set(j->err, "checkpoint %s: tensor '%.*s%s' lacks %s", j->name, DFM_ECHO(t->name),
                             !have_dtype ? "dtype" : !have_shape ? "shape" : "data_offsets");
    return 0;
}

static int parse_metadata(Json *j, StFile *f, size_t *cks_pos) {
    if (jexpect(j, '{')) return -1;
    if (jpeek(j) == '}') { j->i++; return 0; }
    for (;;) {
        char *key, *val;
        if (jstring(j, &key, NULL)) return -1;
        if (jexpect(j, ':')) { free(key); return -1; }
        size_t raw;
        if (jstring(j, &val, &raw)) { free(key); return -1; }
        for (int k = 0; k < f->n_meta; k++)
            if (!strcmp(f->meta[k].key, key)) {
                free(key);
                free(val);
                return jfail(j, "repeated metadata key");
            }
        StMeta *nm = realloc(f->meta, (size_t)(f->n_meta + 1) * sizeof *nm);
        if (!nm) { free(key); free(val); return dfm_error_set(j->err, "checkpoint %s: out of memory", j->name); }
        f->meta = nm;
        f->meta[f->n_meta].key = key;
        f->meta[f->n_meta].value = val;
        f->n_meta++;
        if (!strcmp(key, ST_CHECKSUM_KEY)) *cks_pos = raw;
        char c = jpeek(j);
        j->i++;
        if (c == '}') return 0;
        if (c != ',') { j->i--; return jfail(j, "expected ',' or '}'"); }
    }
}

static int cmp_by_begin(const void *a, const void *b) {
    const StTensor *x = *(const StTensor *const *)a, *y = *(const StTensor *const *)b;
    return (x->begin > y->begin) - (x->begin < y->begin);
}

static int validate_layout(StFile *f, const char *name, DfmError *err) {
    size_t data_size = f->size - f->data_start;
    for (int i = 0; i < f->n_tensors; i++) {
        const StTensor *t = &f->tensors[i];
        for (int k = 0; k < i; k++)
            if (!strcmp(f->tensors[k].name, t->name))
                return dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' appears twice", name, DFM_ECHO(t->name));
        // numel * elem size without overflow (dims are <= 2^40 each, at most 4 dims)
        unsigned __int128 bytes = st_dtype_size(t->dtype);
        for (int d = 0; d < t->ndim; d++) bytes *= (unsigned __int128)t->shape[d];
        if (t->end < t->begin)
            return dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' has data_offsets [%zu, %zu] with end before begin",
                                 name, DFM_ECHO(t->name), t->begin, t->end);
        if (bytes != (unsigned __int128)(t->end - t->begin))
            return dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' (%s, %d dims) spans %zu bytes but its shape needs %llu",
                                 name, DFM_ECHO(t->name), st_dtype_name(t->dtype), t->ndim, t->end - t->begin,
                                 (unsigned long long)bytes);
        if (t->end > data_size)
            return dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' ends at byte %zu of the data but the file holds only "
                                      "%zu data bytes (truncated file?)", name, DFM_ECHO(t->name), t->end, data_size);
    }
    // The tensors must tile the data section exactly: sort by begin and check gaps/overlaps.
    size_t n_order = f->n_tensors > 0 ? (size_t)f->n_tensors : 1;
    StTensor **order = malloc(n_order * sizeof *order);
    if (!order) return dfm_error_set(err, "checkpoint %s: out of memory", name);
    for (int i = 0; i < f->n_tensors; i++) order[i] = &f->tensors[i];
    qsort(order, (size_t)f->n_tensors, sizeof *order, cmp_by_begin);
    size_t pos = 0;
    for (int i = 0; i < f->n_tensors; i++) {
        if (order[i]->begin != pos) {
            int rc = dfm_error_set(err, "checkpoint %s: tensor '%.*s%s' starts at data byte %zu, expected %zu (%s)", name,
                                   DFM_ECHO(order[i]->name), order[i]->begin, pos,
                                   order[i]->begin < pos ? "overlaps the previous tensor" : "gap in the data");
            free(order);
            return rc;
        }
        pos = order[i]->end;
    }
    free(order);
    if (pos != data_size)
        return dfm_error_set(err, "checkpoint %s: the tensors cover %zu data bytes but the file holds %zu (%s)", name, pos,
                             data_size, pos < data_size ? "trailing bytes" : "truncated");
    return 0;
}

// Parses bytes (malloc'd, ownership taken: kept in f, or freed on failure).
static int parse_owned(StFile *f, uint8_t *bytes, size_t size, const char *name, DfmError *err) {
    memset(f, 0, sizeof *f);
    f->bytes = bytes;
    f->size = size;
    if (size < 8) {
        st_free(f);
        return dfm_error_set(err, "checkpoint %s: %zu bytes, too short for a safetensors file (truncated?)", name, size);
    }
    uint64_t n = 0;
    for (int b = 7; b >= 0; b--) n = (n << 8) | bytes[b];
    if (n > MAX_HEADER || n > size - 8) {
        st_free(f);
        return dfm_error_set(err, "checkpoint %s: header length %llu is larger than the file (%zu bytes): truncated or "
                                  "not a safetensors file", name, (unsigned long long)n, size);
    }
    f->data_start = 8 + (size_t)n;

    Json j = {.s = (const char *)f->bytes + 8, .n = (size_t)n, .i = 0, .name = name, .err = err};
    size_t cks_pos = (size_t)-1;
    int rc = jexpect(&j, '{');
    if (!rc && jpeek(&j) == '}') {
        j.i++;
    } else {
        while (!rc) {
            char *key;
            if ((rc = jstring(&j, &key, NULL))) break;
            if ((rc = jexpect(&j, ':'))) { free(key); break; }
            if (!strcmp(key, "__metadata__")) {
                free(key);
                rc = parse_metadata(&j, f, &cks_pos);
            } else {
                StTensor *nt = realloc(f->tensors, (size_t)(f->n_tensors + 1) * sizeof *nt);
                if (!nt) { free(key); rc = dfm_error_set(err, "checkpoint %s: out of memory", name); break; }
                f->tensors = nt;
                StTensor *t = &f->tensors[f->n_tensors++];
                memset(t, 0, sizeof *t);
                t->name = key;
                rc = parse_tensor(&j, t);
            }
            if (rc) break;
            char c = jpeek(&j);
            j.i++;
            if (c == '}') break;
            if (c != ',') { j.i--; rc = jfail(&j, "expected ',' or '}'"); }
        }
    }
    if (!rc) {
        jws(&j);
        if (j.i != j.n) rc = jfail(&j, "unexpected bytes after the header object");
    }
    if (!rc) rc = validate_layout(f, name, err);
    if (!rc && cks_pos != (size_t)-1) {
        const char *want = st_meta_get(f, ST_CHECKSUM_KEY);
        if (strlen(want) != 16 || cks_pos + 16 > (size_t)n) {
            rc = dfm_error_set(err, "checkpoint %s: malformed %s '%.*s%s'", name, ST_CHECKSUM_KEY, DFM_ECHO(want));
        } else {
            // Hash the header with the checksum digits as '0', then the data.
            char *hdr = (char *)f->bytes + 8;
            char saved[16];
            memcpy(saved, hdr + cks_pos, 16);
            memset(hdr + cks_pos, '0', 16);
            uint64_t h = file_checksum(hdr, (size_t)n, f->bytes + f->data_start, f->size - f->data_start);
            memcpy(hdr + cks_pos, saved, 16);
            char got[17];
            snprintf(got, sizeof got, "%016llx", (unsigned long long)h);
            if (memcmp(got, saved, 16))
                rc = dfm_error_set(err, "checkpoint %s: checksum mismatch (stored %.16s, computed %s): the file was altered "
                                        "or damaged", name, saved, got);
            else
                f->checksum_verified = 1;
        }
    }
    if (rc) st_free(f);
    return rc;
}

int st_parse(StFile *f, const uint8_t *bytes, size_t size, const char *name, DfmError *err) {
    memset(f, 0, sizeof *f);
    uint8_t *copy = malloc(size ? size : 1);
    if (!copy) return dfm_error_set(err, "checkpoint %s: out of memory", name);
    memcpy(copy, bytes, size);
    return parse_owned(f, copy, size, name, err);
}

int st_parse_owned(StFile *f, uint8_t *bytes, size_t size, const char *name, DfmError *err) {
    memset(f, 0, sizeof *f);
    return parse_owned(f, bytes, size, name, err);
}

int st_read(StFile *f, const char *path, DfmError *err) {
    memset(f, 0, sizeof *f);
    size_t size = 0;
    char *buf = input_file_read_all(path, "checkpoint ", 0, &size, err);
    if (!buf) return -1;
    return parse_owned(f, (uint8_t *)buf, size, path, err);
}

const StTensor *st_find(const StFile *f, const char *name) {
    for (int i = 0; i < f->n_tensors; i++)
        if (!strcmp(f->tensors[i].name, name)) return &f->tensors[i];
    return NULL;
}

const void *st_tensor_data(const StFile *f, const StTensor *t) { return f->bytes + f->data_start + t->begin; }

const char *st_meta_get(const StFile *f, const char *key) {
    for (int i = 0; i < f->n_meta; i++)
        if (!strcmp(f->meta[i].key, key)) return f->meta[i].value;
    return NULL;
}

// ---------------------------------------------------------------- writing

void st_writer_init(StWriter *w) { memset(w, 0, sizeof *w); }

void st_writer_free(StWriter *w) {
    for (int i = 0; i < w->n; i++) free(w->entries[i].name);
    for (int i = 0; i < w->n_meta; i++) {
        free(w->meta[i].key);
        free(w->meta[i].value);
    }
    free(w->entries);
    free(w->meta);
    memset(w, 0, sizeof *w);
}

void st_writer_add(StWriter *w, const char *name, StDtype dtype, int ndim, const int64_t *shape, const void *data) {
    DFM_ASSERT(ndim >= 0 && ndim <= ST_MAX_DIMS, "tensor '%s': %d dims, at most %d", name, ndim, ST_MAX_DIMS);
    if (w->n == w->cap) {
        int nc = w->cap ? w->cap * 2 : 16;
        StWriterEntry *ne = realloc(w->entries, (size_t)nc * sizeof *ne);
        if (!ne) { w->oom = 1; return; }
        w->entries = ne;
        w->cap = nc;
    }
    StWriterEntry *e = &w->entries[w->n];
    e->name = strdup(name);
    if (!e->name) { w->oom = 1; return; }
    e->dtype = dtype;
    e->ndim = ndim;
    for (int d = 0; d < ndim; d++) e->shape[d] = shape[d];
    e->data = data;
    w->n++;
}

void st_writer_meta(StWriter *w, const char *key, const char *value) {
    if (w->n_meta == w->cap_meta) {
        int nc = w->cap_meta ? w->cap_meta * 2 : 8;
        StMeta *nm = realloc(w->meta, (size_t)nc * sizeof *nm);
        if (!nm) { w->oom = 1; return; }
        w->meta = nm;
        w->cap_meta = nc;
    }
    char *k = strdup(key), *v = strdup(value);
    if (!k || !v) { free(k); free(v); w->oom = 1; return; }
    w->meta[w->n_meta].key = k;
    w->meta[w->n_meta].value = v;
    w->n_meta++;
}

typedef struct Buf {
    char *p;
    size_t n, cap;
    int oom;
} Buf;

static void buf_put(Buf *b, const char *s, size_t n) {
    if (b->oom) return;
    if (b->n + n + 1 > b->cap) {
        size_t nc = b->cap ? b->cap : 4096;
        while (nc < b->n + n + 1) nc *= 2;
        char *np = realloc(b->p, nc);
        if (!np) { b->oom = 1; return; }
        b->p = np;
        b->cap = nc;
    }
    memcpy(b->p + b->n, s, n);
    b->n += n;
    b->p[b->n] = '\0';
}

static void buf_str(Buf *b, const char *s) { buf_put(b, s, strlen(s)); }

static void buf_json_string(Buf *b, const char *s) {
    buf_put(b, "\"", 1);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        char tmp[8];
        switch (c) {
        case '"': buf_put(b, "\\\"", 2); break;
        case '\\': buf_put(b, "\\\\", 2); break;
        case '\n': buf_put(b, "\\n", 2); break;
        case '\t': buf_put(b, "\\t", 2); break;
        case '\r': buf_put(b, "\\r", 2); break;
        default:
            if (c < 0x20) {
                snprintf(tmp, sizeof tmp, "\\u%04x", c);
                buf_put(b, tmp, 6);
            } else {
                buf_put(b, (const char *)&c, 1);
            }
        }
    }
    buf_put(b, "\"", 1);
}

uint8_t *st_writer_serialize(const StWriter *w, size_t *size) {
    if (w->oom) return NULL;
    Buf h = {0};
    buf_str(&h, "{\"__metadata__\":{");
    for (int i = 0; i < w->n_meta; i++) {
        if (!strcmp(w->meta[i].key, ST_CHECKSUM_KEY)) continue;  // we write our own
        buf_json_string(&h, w->meta[i].key);
        buf_str(&h, ":");
        buf_json_string(&h, w->meta[i].value);
        buf_str(&h, ",");
    }
    buf_json_string(&h, ST_CHECKSUM_KEY);
    buf_str(&h, ":\"");
    size_t cks_pos = h.n;
    buf_str(&h, "0000000000000000\"}");
    size_t off = 0;
    for (int i = 0; i < w->n; i++) {
        const StWriterEntry *e = &w->entries[i];
        size_t bytes = st_dtype_size(e->dtype);
        char tmp[160];
        buf_str(&h, ",");
        buf_json_string(&h, e->name);
        snprintf(tmp, sizeof tmp, ":{\"dtype\":\"%s\",\"shape\":[", st_dtype_name(e->dtype));
        buf_str(&h, tmp);
        for (int d = 0; d < e->ndim; d++) {
            snprintf(tmp, sizeof tmp, "%s%lld", d ? "," : "", (long long)e->shape[d]);
            buf_str(&h, tmp);
            bytes *= (size_t)e->shape[d];
        }
        snprintf(tmp, sizeof tmp, "],\"data_offsets\":[%zu,%zu]}", off, off + bytes);
        buf_str(&h, tmp);
        off += bytes;
    }
    buf_str(&h, "}");
    while (h.n % 8) buf_str(&h, " ");  // align the data section to 8 bytes
    if (h.oom) {
        free(h.p);
        return NULL;
    }
    size_t total = 8 + h.n + off;
    uint8_t *out = malloc(total);
    if (!out) {
        free(h.p);
        return NULL;
    }
    uint64_t n = h.n;
    for (int b = 0; b < 8; b++) out[b] = (uint8_t)(n >> (8 * b));
    memcpy(out + 8, h.p, h.n);
    size_t pos = 8 + h.n;
    for (int i = 0; i < w->n; i++) {
        const StWriterEntry *e = &w->entries[i];
        size_t bytes = st_dtype_size(e->dtype);
        for (int d = 0; d < e->ndim; d++) bytes *= (size_t)e->shape[d];
        if (bytes) memcpy(out + pos, e->data, bytes);  // little-endian host (x86-64)
        pos += bytes;
    }
    uint64_t hash = file_checksum(out + 8, h.n, out + 8 + h.n, off);
    char hex[17];
    snprintf(hex, sizeof hex, "%016llx", (unsigned long long)hash);
    memcpy(out + 8 + cks_pos, hex, 16);
    free(h.p);
    *size = total;
    return out;
}

int st_writer_write(const StWriter *w, const char *path, DfmError *err) {
    size_t size;
    uint8_t *bytes = st_writer_serialize(w, &size);
    if (!bytes) return dfm_error_set(err, "checkpoint %s: out of memory while serialising", path);
    // The atomic-file messages start with the path; prefix them with "checkpoint".
    DfmError e = {0};
    AtomicFile af;
    int rc = atomic_file_open(&af, path, "wb", &e);
    if (!rc) {
        af.sync_dir = true;  // a checkpoint must survive a power loss once written
        if (fwrite(bytes, 1, size, af.f) != size) {
            atomic_file_abort(&af);  // keeps errno from the failed fwrite
            rc = dfm_error_set(&e, "%s: write failed (%s)", path, strerror(errno));
        } else {
            rc = atomic_file_commit(&af, &e);
        }
    }
    free(bytes);
    if (rc) return dfm_error_set(err, "checkpoint %s", e.msg);
    return 0;
}
