// The axiomatic pipeline on shapes: per-shape precompute (the normalised mesh and its spectrum,
// geom/shape_prepare.h, then the WKS) and the match src → tgt (FM fit → point map → ZoomOut).
#include <stdlib.h>
#include <string.h>

#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/nn_cells.h"
#include "geom/descriptors.h"
#include "geom/shape_prepare.h"

AxiomaticShapeParams fmap_axiomatic_shape_defaults(void) {
    AxiomaticShapeParams p = {.k_eig = 120, .n_wks = GEOM_WKS_PYFM_ENERGIES, .wks_k = 50,
                               .descr_step = GEOM_WKS_PYFM_STEP, .ops_k = 0};
    return p;
}

void fmap_axiomatic_shape_free(AxiomaticShape *s) {
    if (!s) return;
    mesh_free(&s->mesh);
    geom_operators_free(&s->ops);
    fmap_axiomatic_ops_free(&s->fm_ops);
    fmap_nn_clusters_free(&s->clusters);
    free(s->descr);
    memset(s, 0, sizeof *s);
}

FmapBasis fmap_axiomatic_basis(const AxiomaticShape *s) {
    FmapBasis b = {s->ops.nv, s->ops.k, s->ops.evecs, s->ops.mass, s->ops.evals};
    return b;
}

typedef struct Clock {
    double wall, cpu;
} Clock;
static Clock clock_now(void) { return (Clock){dfm_now_ms(), dfm_cpu_ms()}; }
// Adds the time since c to *t and returns the time now.
static Clock clock_add(AxiomaticStageTime *t, Clock c) {
    Clock n = clock_now();
    t->wall_ms += n.wall - c.wall, t->cpu_ms += n.cpu - c.cpu;
    return n;
}

static int check_params(const AxiomaticShapeParams *sp, const char *name, DfmError *err) {
    if (!sp || sp->k_eig < 2 || sp->wks_k < 2 || sp->wks_k > sp->k_eig || sp->n_wks < 1 || sp->descr_step < 1)
        return dfm_error_set(err, "%s: bad shape parameters (k_eig %d, wks_k %d, n_wks %d, descr_step %d)", name,
                             sp ? sp->k_eig : 0, sp ? sp->wks_k : 0, sp ? sp->n_wks : 0, sp ? sp->descr_step : 0);
    return 0;
}

// Everything after the normalised mesh is in s->mesh: the spectrum at K = k_eig
// (geom_shape_operators: built, or through the operator cache), the WKS, the FM operators and
// the clusters.
static int prepare(AxiomaticShape *s, const AxiomaticShapeParams *sp, const char *name, DfmError *err) {
    const double t0 = dfm_now_ms();
    const int nv = s->mesh.nv, k = sp->k_eig;
    if (k >= nv)
        return dfm_error_set(err, "%s: %d eigenpairs requested but the mesh has only %d vertices (need k < V)", name,
                             k, nv);
    int ne = sp->n_wks, wk = sp->wks_k;
    double *phi_w = NULL;
    int rc = -1;
    OpCacheConfig cc;
    if (sp->cache) cc = *sp->cache, cc.normalized = 1;  // geom_shape_read normalised the mesh
    ShapeOpsOptions so = {.k = k, .cache = sp->cache ? &cc : NULL, .parts = OPERATORS_SPECTRUM};
    ShapeOpsInfo info;
    DfmError local = {0};
    if (geom_shape_operators(&s->ops, &info, &s->mesh, &so, &local)) {
        dfm_error_set(err, "%s: %s", name, local.msg);
        goto done;
    }
    s->cache_status = (int)info.status;
    if (info.status == OP_CACHE_DISABLED) {
        s->times.laplacian.wall_ms += info.build.ms_laplacian, s->times.laplacian.cpu_ms += info.build.cpu_ms_laplacian;
        s->times.eigs.wall_ms += info.build.ms_eigs, s->times.eigs.cpu_ms += info.build.cpu_ms_eigs;
    } else {
        s->times.cache.wall_ms += info.cache_ms, s->times.cache.cpu_ms += info.cache_cpu_ms;
    }
    const double *evals = s->ops.evals, *evecs = s->ops.evecs;
    Clock c = clock_now();
    s->p = (ne + sp->descr_step - 1) / sp->descr_step;
    s->descr = malloc(sizeof(double) * (size_t)nv * s->p);  // (V, p)
    phi_w = malloc(sizeof(double) * (size_t)nv * wk);       // (V, wks_k) contiguous
    if (!s->descr || !phi_w) {
        dfm_error_set(err, "%s: out of memory for the WKS (V=%d, %d energies)", name, nv, ne);
        goto done;
    }
    for (int v = 0; v < nv; v++) memcpy(phi_w + (size_t)v * wk, evecs + (size_t)v * k, sizeof(double) * wk);
    if (geom_wks_subsampled(s->descr, evals, phi_w, nv, wk, ne, sp->descr_step, err) < 0) goto done;
    c = clock_add(&s->times.descr, c);
    if (sp->ops_k > 0) {
        if (sp->ops_k > k) {
            dfm_error_set(err, "%s: ops_k=%d exceeds the %d eigenpairs computed", name, sp->ops_k, k);
            goto done;
        }
        FmapBasis b = fmap_axiomatic_basis(s);
        if (fmap_axiomatic_ops_build(&s->fm_ops, &b, s->descr, s->p, sp->ops_k, &s->mesh, err)) goto done;
    }
    c = clock_add(&s->times.fm_ops, c);
    if (sp->nn_clusters >= 0) {
        int m = sp->nn_clusters > 0 ? sp->nn_clusters : nv / 20;
        if (m < 1) m = 1;
        if (m > nv) m = nv;
        if (fmap_nn_clusters_build_chunked(&s->clusters, evecs, nv, k, k, nv / m, err)) goto done;
    }
    clock_add(&s->times.clusters, c);
    rc = 0;
done:
    free(phi_w);
    s->ms_total += dfm_now_ms() - t0;
    return rc;
}

// The normalised mesh of path into *m, its time into *read.
static int read_shape(Mesh *m, AxiomaticStageTime *read, const char *path, DfmError *err) {
    Clock c = clock_now();
    int rc = geom_shape_read(m, NULL, path, err);
    clock_add(read, c);
    return rc;
}

int fmap_axiomatic_shape_load(AxiomaticShape *s, const char *path, const AxiomaticShapeParams *sp,
                              DfmError *err) {
    memset(s, 0, sizeof *s);
    if (check_params(sp, path, err) || read_shape(&s->mesh, &s->times.read, path, err)) return -1;
    s->ms_total = s->times.read.wall_ms;
    if (prepare(s, sp, path, err)) {
        fmap_axiomatic_shape_free(s);
        return -1;
    }
    return 0;
}

int fmap_axiomatic_shape_from_mesh(AxiomaticShape *s, const Mesh *m, const AxiomaticShapeParams *sp,
                                   DfmError *err) {
    memset(s, 0, sizeof *s);
    if (check_params(sp, "<mesh>", err) || geom_shape_from_mesh(&s->mesh, NULL, m, "<mesh>", err)) return -1;
    if (prepare(s, sp, "<mesh>", err)) {
        fmap_axiomatic_shape_free(s);
        return -1;
    }
    return 0;
}

static void *dup_bytes(const void *p, size_t n) {
    if (!p) return NULL;
    void *q = malloc(n ? n : 1);
    if (q) memcpy(q, p, n);
    return q;
}

int fmap_axiomatic_shape_copy(AxiomaticShape *dst, const AxiomaticShape *src, DfmError *err) {
    memset(dst, 0, sizeof *dst);
    const size_t nv = (size_t)src->ops.nv, p = (size_t)src->p;
    DfmError ignore = {0};
    int oom = mesh_copy(&dst->mesh, &src->mesh) != 0;
    oom = geom_operators_copy(&dst->ops, &src->ops, &ignore) || oom;
    dst->p = src->p;
    dst->ms_total = src->ms_total, dst->times = src->times, dst->cache_status = src->cache_status;
    dst->descr = dup_bytes(src->descr, sizeof(double) * nv * p);
    oom = oom || !dst->descr;
    const AxiomaticOps *o = &src->fm_ops;
    if (o->k > 0) {
        const size_t ok = (size_t)o->k, op = (size_t)o->p;
        dst->fm_ops.k = o->k, dst->fm_ops.p = o->p;
        dst->fm_ops.a = dup_bytes(o->a, sizeof(double) * ok * op);
        dst->fm_ops.mult = dup_bytes(o->mult, sizeof(double) * op * ok * ok);
        dst->fm_ops.orient = dup_bytes(o->orient, sizeof(double) * op * ok * ok);
        oom = oom || !dst->fm_ops.a || !dst->fm_ops.mult || (o->orient && !dst->fm_ops.orient);
    }
    const FmapNNClusters *c = &src->clusters;
    if (c->n > 0) {
        dst->clusters.n = c->n, dst->clusters.m = c->m;
        dst->clusters.order = dup_bytes(c->order, sizeof(int) * (size_t)c->n);
        dst->clusters.start = dup_bytes(c->start, sizeof(int) * ((size_t)c->m + 1));
        dst->clusters.label = dup_bytes(c->label, sizeof(int) * (size_t)c->n);
        oom = oom || !dst->clusters.order || !dst->clusters.start || !dst->clusters.label;
    }
    if (oom) {
        fmap_axiomatic_shape_free(dst);
        return dfm_error_set(err, "fmap_axiomatic_shape_copy: out of memory (V=%d, K=%d)", src->ops.nv, src->ops.k);
    }
    return 0;
}

static int same_mesh(const Mesh *a, const Mesh *b) {
    return a->nv == b->nv && a->nf == b->nf &&
           !memcmp(a->verts, b->verts, sizeof(double) * 3 * (size_t)a->nv) &&
           !memcmp(a->faces, b->faces, sizeof(int) * 3 * (size_t)a->nf);
}

int fmap_axiomatic_shape_load_pair(AxiomaticShape *src, AxiomaticShape *tgt, const char *path_src,
                                   const char *path_tgt, const AxiomaticShapeParams *sp, int *shared,
                                   DfmError *err) {
    memset(tgt, 0, sizeof *tgt);
    if (shared) *shared = 0;
    if (fmap_axiomatic_shape_load(src, path_src, sp, err)) return -1;
    // The target's normalised mesh first: when it is the source's (same file, or the same
    // bytes under another name), its preparation is the source's and is copied, not repeated.
    Mesh m = {0};
    AxiomaticStageTime read = {0, 0};
    if (read_shape(&m, &read, path_tgt, err)) {
        fmap_axiomatic_shape_free(src);
        return -1;
    }
    int rc;
    if (same_mesh(&m, &src->mesh)) {
        mesh_free(&m);
        rc = fmap_axiomatic_shape_copy(tgt, src, err);
        if (rc == 0) {
            memset(&tgt->times, 0, sizeof tgt->times);
            tgt->times.read = read;
            tgt->ms_total = read.wall_ms;
        }
        if (shared) *shared = 1;
    } else {
        tgt->mesh = m;
        tgt->times.read = read;
        tgt->ms_total = read.wall_ms;
        rc = prepare(tgt, sp, path_tgt, err);
        if (rc) fmap_axiomatic_shape_free(tgt);
    }
    if (rc) fmap_axiomatic_shape_free(src);
    return rc;
}
int fmap_axiomatic_match(int *p2p_st, int *p2p_st_fm, const AxiomaticShape *src, const AxiomaticShape *tgt,
                         const AxiomaticParams *fp, const ZoomOutParams *zo, AxiomaticTimes *times,
                         DfmError *err) {
    AxiomaticTimes tm = {0};
    if (src->p != tgt->p)
        return dfm_error_set(err, "fmap_axiomatic_match: %d descriptors on the source, %d on the target", src->p,
                             tgt->p);
    if (zo && zo->k_init != fp->k)
        return dfm_error_set(err, "fmap_axiomatic_match: ZoomOut starts at k=%d but the map has k=%d", zo->k_init,
                             fp->k);
    // x = tgt, y = src: C_xy A_tgt ≈ A_src, and its point map sends src vertices to tgt.
    FmapBasis bx = fmap_axiomatic_basis(tgt), by = fmap_axiomatic_basis(src);
    const int k = fp->k;
    double *c = malloc(sizeof(double) * (size_t)k * k);  // (k, k) C_{tgt→src}
    if (!c) return dfm_error_set(err, "fmap_axiomatic_match: out of memory");
    Clock c0 = clock_now();
    int rc;
    if (tgt->fm_ops.k == k && src->fm_ops.k == k && tgt->fm_ops.orient && src->fm_ops.orient)
        rc = fmap_axiomatic_fit_ops(c, &bx, &by, &tgt->fm_ops, &src->fm_ops, fp, err);
    else
        rc = fmap_axiomatic_fit(c, &bx, &by, tgt->descr, src->descr, src->p, &tgt->mesh, &src->mesh, fp, err);
    Clock c1 = clock_now();
    tm.fit_ms = c1.wall - c0.wall, tm.fit_cpu_ms = c1.cpu - c0.cpu;
    // The point map of the fitted C is also ZoomOut's first map (fmap_zoomout_continue).
    int *p2p_fm = p2p_st_fm ? p2p_st_fm : zo ? malloc(sizeof(int) * (size_t)src->ops.nv) : p2p_st;  // (V_src)
    if (rc == 0 && !p2p_fm) rc = dfm_error_set(err, "fmap_axiomatic_match: out of memory");
    if (rc == 0) {
        c0 = clock_now();
        rc = fmap_pointmap_from_C(p2p_fm, c, k, k, &bx, &by, err);
        c1 = clock_now();
        tm.p2p_ms = c1.wall - c0.wall, tm.p2p_cpu_ms = c1.cpu - c0.cpu;
        if (rc == 0 && !zo && p2p_fm != p2p_st) memcpy(p2p_st, p2p_fm, sizeof(int) * (size_t)src->ops.nv);
    }
    if (rc == 0 && zo) {
        c0 = clock_now();
        FmapBasis bz = by;
        if (fp->zoomout_lstsq) bz.mass = NULL;
        ZoomOutParams z = *zo;
        if (!z.brute_force && !z.clusters_x && tgt->clusters.n == tgt->ops.nv &&
            (z.n_clusters == 0 || z.n_clusters == tgt->clusters.m))
            z.clusters_x = &tgt->clusters;
        rc = fmap_zoomout_continue(NULL, p2p_st, c, p2p_fm, &bx, &bz, &z, err);
        c1 = clock_now();
        tm.zoomout_ms = c1.wall - c0.wall, tm.zoomout_cpu_ms = c1.cpu - c0.cpu;
    }
    if (p2p_fm != p2p_st_fm && p2p_fm != p2p_st) free(p2p_fm);
    free(c);
    if (times) *times = tm;
    return rc;
}
