// A shape from its mesh file: the normalised mesh and its operators (see shape_prepare.h).
#include "geom/shape_prepare.h"

#include <string.h>

#include "core/timer.h"
#include "geom/mesh_io.h"

int geom_shape_read(Mesh *mesh, MeshNormalization *norm, const char *path, DfmError *err) {
    if (mesh_read(path, mesh, err)) return -1;
    if (mesh_normalize(mesh, norm, err)) {
        mesh_free(mesh);
        return -1;
    }
    return 0;
}

int geom_shape_from_mesh(Mesh *mesh, MeshNormalization *norm, const Mesh *src, const char *name, DfmError *err) {
    if (mesh_copy(mesh, src)) {
        memset(mesh, 0, sizeof *mesh);
        return dfm_error_set(err, "%s: out of memory for a copy of the mesh (%d vertices)", name ? name : "<mesh>",
                             src->nv);
    }
    if (mesh_normalize(mesh, norm, err)) {
        mesh_free(mesh);
        return -1;
    }
    return 0;
}

int geom_shape_operators(Operators *ops, ShapeOpsInfo *info, const Mesh *mesh, const ShapeOpsOptions *o,
                         DfmError *err) {
    memset(ops, 0, sizeof *ops);
    ShapeOpsInfo inf;
    memset(&inf, 0, sizeof inf);
    int rc = -1;
    if (o->k >= mesh->nv || o->k < 1) {
        rc = dfm_error_set(err, "%d eigenpairs requested but the mesh has %d vertices (need 1 ≤ K < V)", o->k,
                           mesh->nv);
    } else if (!o->cache || !o->cache->enabled) {
#pragma omp critical(dfm_arpack)
        rc = geom_operators_build_parts(mesh, o->k, o->parts, ops, &inf.build, err);
    } else {
        const OpCacheConfig cc = *o->cache;
        const double w0 = dfm_now_ms(), c0 = dfm_cpu_ms();
        // A hit: read without the lock (a missing or bad file is handled, with its warning,
        // by op_cache_load_or_build below).
        char path[4200];
        DfmError ignore = {0};
        if (op_cache_path(&cc, mesh, o->k, path, sizeof path, &ignore) == 0 &&
            op_cache_read_file(path, op_cache_key(mesh, o->k, cc.normalized), mesh->nv, mesh->nf, o->k, ops, &ignore) == 0) {
            inf.status = OP_CACHE_HIT;
            rc = 0;
        } else {
#pragma omp critical(dfm_arpack)
            rc = op_cache_load_or_build(&cc, mesh, o->k, ops, &inf.status, err);
        }
        if (rc == 0 && o->parts == OPERATORS_SPECTRUM) geom_operators_keep_spectrum(ops);
        inf.cache_ms = dfm_now_ms() - w0, inf.cache_cpu_ms = dfm_cpu_ms() - c0;
    }
    if (info) *info = inf;
    return rc;
}
