// libdfm: meshes (include/dfm/mesh.h) over geom/mesh_io.h, mesh_validate.h, mesh_normalize.h.
#include "dfm/mesh.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "geom/mesh_io.h"
#include "geom/mesh_normalize.h"
#include "geom/mesh_validate.h"
#include "lib/handles.h"

DFM_API const char *dfm_version(void) { return "0.1.0"; }

DFM_API DfmMesh *dfm_mesh_read(const char *path, DfmError *err) {
    if (!path) return dfm_error_set(err, "dfm_mesh_read: path is NULL"), NULL;
    DfmMesh *h = calloc(1, sizeof *h);
    if (!h) return dfm_error_set(err, "%s: out of memory", path), NULL;
    if (mesh_read(path, &h->m, err)) {
        free(h);
        return NULL;
    }
    return h;
}

DFM_API DfmMesh *dfm_mesh_from_arrays(const double *verts, int nv, const int *faces, int nf, DfmError *err) {
    if (nv < 1 || nf < 1 || !verts || !faces)
        return dfm_error_set(err, "dfm_mesh_from_arrays: need vertices (nv = %d) and faces (nf = %d), both non-empty",
                             nv, nf),
               NULL;
    if ((size_t)nv > (size_t)INT32_MAX / 3 || (size_t)nf > (size_t)INT32_MAX / 3)
        return dfm_error_set(err, "dfm_mesh_from_arrays: %d vertices, %d faces: too many", nv, nf), NULL;
    DfmMesh *h = calloc(1, sizeof *h);
    double *v = malloc(sizeof(double) * 3 * (size_t)nv);
    int *f = malloc(sizeof(int) * 3 * (size_t)nf);
    if (!h || !v || !f) {
        free(h), free(v), free(f);
        return dfm_error_set(err, "dfm_mesh_from_arrays: out of memory (%d vertices, %d faces)", nv, nf), NULL;
    }
    memcpy(v, verts, sizeof(double) * 3 * (size_t)nv);
    memcpy(f, faces, sizeof(int) * 3 * (size_t)nf);
    h->m = (Mesh){.nv = nv, .nf = nf, .verts = v, .faces = f};
    if (mesh_validate(&h->m, "dfm_mesh_from_arrays", NULL, NULL, err)) {
        dfm_mesh_free(h);
        return NULL;
    }
    return h;
}

DFM_API void dfm_mesh_free(DfmMesh *mesh) {
    if (!mesh) return;
    mesh_free(&mesh->m);
    free(mesh);
}

DFM_API int dfm_mesh_num_vertices(const DfmMesh *mesh) { return mesh ? mesh->m.nv : 0; }
DFM_API int dfm_mesh_num_faces(const DfmMesh *mesh) { return mesh ? mesh->m.nf : 0; }

DFM_API void dfm_mesh_vertices(double *verts, const DfmMesh *mesh) {
    if (verts && mesh) memcpy(verts, mesh->m.verts, sizeof(double) * 3 * (size_t)mesh->m.nv);
}

DFM_API void dfm_mesh_faces(int *faces, const DfmMesh *mesh) {
    if (faces && mesh) memcpy(faces, mesh->m.faces, sizeof(int) * 3 * (size_t)mesh->m.nf);
}

DFM_API int dfm_mesh_normalize(DfmMesh *mesh, DfmError *err) {
    if (!mesh) return dfm_error_set(err, "dfm_mesh_normalize: mesh is NULL");
    return mesh_normalize(&mesh->m, NULL, err);
}

DFM_API double dfm_mesh_area(const DfmMesh *mesh) { return mesh ? mesh_area(&mesh->m) : 0; }

DFM_API int dfm_mesh_write_off(const char *path, const DfmMesh *mesh, DfmError *err) {
    if (!path || !mesh) return dfm_error_set(err, "dfm_mesh_write_off: path and mesh must not be NULL");
    return mesh_write_off(path, &mesh->m, err);
}
