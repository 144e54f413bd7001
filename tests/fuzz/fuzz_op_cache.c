// libFuzzer target for the operator cache reader (geom/op_cache.h: a safetensors file with the
// request in its metadata), built and run by tests/fuzz/run.sh. The first byte is a mode, the
// rest is the file:
//   bit 0: request the key, V, F and K the file's metadata names (else fixed ones), so the
//          request checks pass and the reader goes on to the tensors and the sparse structure;
//   bit 1: when the bytes parse as safetensors (without a checksum entry, which a fuzzer cannot
//          forge), write them again with st_writer, which adds a matching checksum, so
//          malformed shapes, counts and CSR arrays reach the structural checks.
// V and K are bounded (the tensors' sizes bound every allocation by the input size anyway).
// Contract: success gives operators whose counts equal the request and whose CSR matrices are
// well formed (row pointers monotone from 0 to nnz, columns in range and increasing);
// failure names the input and leaves the operators zeroed.
#include <stdint.h>

#include "core/safetensors.h"
#include "fuzz_check.h"
#include "geom/op_cache.h"
#include "geom/sparse.h"

// The bytes written again with a matching checksum (malloc'd, *size set), or NULL.
static uint8_t *with_checksum(const uint8_t *file, size_t n, size_t *size) {
    StFile f;
    DfmError err = {0};
    if (st_parse(&f, file, n, "fuzz", &err)) return NULL;
    StWriter w;
    st_writer_init(&w);
    for (int i = 0; i < f.n_tensors; i++) {
        const StTensor *t = &f.tensors[i];
        st_writer_add(&w, t->name, t->dtype, t->ndim, t->shape, st_tensor_data(&f, t));
    }
    for (int i = 0; i < f.n_meta; i++)
        if (strcmp(f.meta[i].key, ST_CHECKSUM_KEY)) st_writer_meta(&w, f.meta[i].key, f.meta[i].value);
    uint8_t *out = w.oom ? NULL : st_writer_serialize(&w, size);
    st_writer_free(&w);
    st_free(&f);
    return out;
}

// A decimal metadata value in [lo, hi], or -1.
static long long meta_in(const StFile *f, const char *key, long long lo, long long hi) {
    const char *s = st_meta_get(f, key);
    if (!s) return -1;
    char *end;
    long long v = strtoll(s, &end, 10);
    return *s && !*end && v >= lo && v <= hi ? v : -1;
}

// geom_operators_free without linking the operator builder.
static void free_ops(Operators *o) {
    free(o->mass);
    free(o->evals);
    free(o->evecs);
    free(o->frames);
    sparse_free(&o->L);
    sparse_free(&o->gradX);
    sparse_free(&o->gradY);
}

static void check_csr(const SparseD *s, int n) {
    fuzz_check(s->rows == n && s->cols == n && s->rowptr[0] == 0 && s->rowptr[n] == s->nnz, "CSR bounds");
    for (int i = 0; i < n; i++)
        for (int p = s->rowptr[i]; p < s->rowptr[i + 1]; p++) {
            fuzz_check(s->colind[p] >= 0 && s->colind[p] < n, "CSR column in range");
            fuzz_check(p == s->rowptr[i] || s->colind[p] > s->colind[p - 1], "CSR columns increasing");
        }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 2) return 0;
    int mode = data[0];
    const uint8_t *file = data + 1;
    size_t n = size - 1;
    uint8_t *fixed = NULL;
    if (mode & 2) {
        size_t m = 0;
        fixed = with_checksum(file, n, &m);
        if (fixed) file = fixed, n = m;
    }
    uint64_t key = 0x0123456789abcdefull;
    int nv = 3, nf = 1, k = 2;
    if (mode & 1) {
        StFile f;
        DfmError err = {0};
        if (st_parse(&f, file, n, "fuzz", &err) == 0) {
            const char *ks = st_meta_get(&f, "key");
            long long v = meta_in(&f, "nv", 1, 4096), fc = meta_in(&f, "nf", 0, 1000000), kk = meta_in(&f, "k", 1, 4096);
            if (ks && v > 0 && fc >= 0 && kk > 0) {
                key = strtoull(ks, NULL, 16);
                nv = (int)v, nf = (int)fc, k = (int)kk;
            }
            st_free(&f);
        }
    }
    Operators ops;
    DfmError err = {0};
    int rc = op_cache_read_bytes(file, n, "fuzz.ops.safetensors", key, nv, nf, k, &ops, &err);
    if (rc == 0) {
        fuzz_check(ops.nv == nv && ops.k == k && ops.mass && ops.evals && ops.evecs && ops.frames, "counts on success");
        check_csr(&ops.L, nv);
        check_csr(&ops.gradX, nv);
        check_csr(&ops.gradY, nv);
        free_ops(&ops);
    } else {
        fuzz_check_failure(rc, err.failed, err.msg, "fuzz.ops.safetensors");
        fuzz_check(ops.mass == NULL && ops.evecs == NULL && ops.L.rowptr == NULL, "zeroed operators on failure");
    }
    free(fixed);
    return 0;
}
