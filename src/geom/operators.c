#include "geom/operators.h"

#include <stdlib.h>
#include <string.h>

#include "core/timer.h"
#include "geom/eigen.h"
#include "geom/frames.h"
#include "geom/grad_ops.h"
#include "geom/laplacian.h"
#include "geom/mesh_normalize.h"
#include "geom/normals.h"

typedef struct Clock {
    double wall, cpu;
} Clock;
static Clock clock_now(void) { return (Clock){dfm_now_ms(), dfm_cpu_ms()}; }

int geom_operators_build_parts(const Mesh *m, int k, OperatorsParts parts, Operators *ops,
                               OperatorsTimings *timings, DfmError *err) {
    memset(ops, 0, sizeof *ops);
    if (timings) memset(timings, 0, sizeof *timings);
    const int nv = m->nv;
    const int all = parts == OPERATORS_ALL;
    if (nv < 3 || m->nf < 1) return dfm_error_set(err, "operators: mesh has %d vertices and %d faces", nv, m->nf);
    if (k < 1 || k > nv - 1)
        return dfm_error_set(err, "operators: K = %d eigenpairs requested, must be in [1, V-1] = [1, %d]", k, nv - 1);
    Clock t0 = clock_now();
    ops->nv = nv;
    ops->k = k;
    ops->mass = malloc(sizeof(double) * (size_t)nv);
    ops->evals = malloc(sizeof(double) * (size_t)k);
    ops->evecs = malloc(sizeof(double) * (size_t)nv * (size_t)k);
    if (all) ops->frames = malloc(sizeof(double) * 9 * (size_t)nv);
    double *normals = all ? malloc(sizeof(double) * 3 * (size_t)nv) : NULL;  // (V, 3)
    if (!ops->mass || !ops->evals || !ops->evecs || (all && (!ops->frames || !normals))) {
        free(normals);
        geom_operators_free(ops);
        return dfm_error_set(err, "operators: out of memory for V = %d, K = %d", nv, k);
    }
    ops->area = mesh_area(m);
    if (geom_cotan_laplacian(m, &ops->L, ops->mass, err)) goto fail;
    Clock t1 = clock_now();
    if (geom_eigs(&ops->L, ops->mass, k, 0.0, ops->evals, ops->evecs, err)) goto fail;
    Clock t2 = clock_now(), t3 = t2, t4 = t2;
    if (all) {
        if (geom_vertex_normals(normals, m, NULL, err)) goto fail;
        geom_tangent_frames(ops->frames, normals, nv);
        t3 = clock_now();
        if (geom_grad_operators(&ops->gradX, &ops->gradY, m, ops->frames, err)) goto fail;
        t4 = clock_now();
    } else {
        sparse_free(&ops->L);
    }
    free(normals);
    if (timings) {
        timings->ms_laplacian = t1.wall - t0.wall;
        timings->ms_eigs = t2.wall - t1.wall;
        timings->ms_frames = t3.wall - t2.wall;
        timings->ms_grad = t4.wall - t3.wall;
        timings->ms_total = t4.wall - t0.wall;
        timings->cpu_ms_laplacian = t1.cpu - t0.cpu;
        timings->cpu_ms_eigs = t2.cpu - t1.cpu;
        timings->cpu_ms_frames = t3.cpu - t2.cpu;
        timings->cpu_ms_grad = t4.cpu - t3.cpu;
        timings->cpu_ms_total = t4.cpu - t0.cpu;
    }
    return 0;
fail:
    free(normals);
    geom_operators_free(ops);
    return -1;
}

int geom_operators_build_timed(const Mesh *m, int k, Operators *ops, OperatorsTimings *timings, DfmError *err) {
    return geom_operators_build_parts(m, k, OPERATORS_ALL, ops, timings, err);
}

int geom_operators_build(const Mesh *m, int k, Operators *ops, DfmError *err) {
    return geom_operators_build_timed(m, k, ops, NULL, err);
}

void geom_operators_free(Operators *ops) {
    if (!ops) return;
    free(ops->mass);
    free(ops->evals);
    free(ops->evecs);
    free(ops->frames);
    sparse_free(&ops->L);
    sparse_free(&ops->gradX);
    sparse_free(&ops->gradY);
    memset(ops, 0, sizeof *ops);
}

void geom_operators_keep_spectrum(Operators *ops) {
    free(ops->frames);
    ops->frames = NULL;
    sparse_free(&ops->L);
    sparse_free(&ops->gradX);
    sparse_free(&ops->gradY);
}

static void *dup_bytes(const void *p, size_t n) {
    if (!p) return NULL;
    void *q = malloc(n ? n : 1);
    if (q) memcpy(q, p, n);
    return q;
}

// A copy of s (empty stays empty). Returns 0 or -1 (out of memory; d zeroed).
static int sparse_copy(SparseD *d, const SparseD *s) {
    memset(d, 0, sizeof *d);
    if (!s->rowptr) return 0;
    d->rows = s->rows, d->cols = s->cols, d->nnz = s->nnz;
    d->rowptr = dup_bytes(s->rowptr, sizeof(int) * ((size_t)s->rows + 1));
    d->colind = dup_bytes(s->colind, sizeof(int) * (size_t)s->nnz);
    d->val = dup_bytes(s->val, sizeof(double) * (size_t)s->nnz);
    if (d->rowptr && (d->colind || !s->colind) && (d->val || !s->val)) return 0;
    sparse_free(d);
    return -1;
}

int geom_operators_copy(Operators *dst, const Operators *src, DfmError *err) {
    memset(dst, 0, sizeof *dst);
    const size_t nv = (size_t)src->nv, k = (size_t)src->k;
    dst->nv = src->nv, dst->k = src->k, dst->area = src->area;
    dst->mass = dup_bytes(src->mass, sizeof(double) * nv);
    dst->evals = dup_bytes(src->evals, sizeof(double) * k);
    dst->evecs = dup_bytes(src->evecs, sizeof(double) * nv * k);
    dst->frames = dup_bytes(src->frames, sizeof(double) * 9 * nv);
    int oom = (src->mass && !dst->mass) || (src->evals && !dst->evals) || (src->evecs && !dst->evecs) ||
              (src->frames && !dst->frames);
    oom = sparse_copy(&dst->L, &src->L) || oom;
    oom = sparse_copy(&dst->gradX, &src->gradX) || oom;
    oom = sparse_copy(&dst->gradY, &src->gradY) || oom;
    if (oom) {
        geom_operators_free(dst);
        return dfm_error_set(err, "operators: out of memory for a copy (V = %d, K = %d)", src->nv, src->k);
    }
    return 0;
}
