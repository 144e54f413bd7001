// libdfm: Laplacian, mass and eigenbasis (include/dfm/operators.h) over geom/laplacian.h and
// geom/eigen.h.
#include "dfm/operators.h"

#include <stdlib.h>
#include <string.h>

#include "geom/eigen.h"
#include "geom/laplacian.h"
#include "lib/handles.h"

// L and M of the mesh; mass (V) caller-allocated. Returns 0 or -1 with err set.
static int laplacian(SparseD *L, double *mass, const Mesh *m, DfmError *err) {
    memset(L, 0, sizeof *L);
    return geom_cotan_laplacian(m, L, mass, err);
}

DFM_API int dfm_laplacian_nnz(const DfmMesh *mesh, DfmError *err) {
    if (!mesh) return dfm_error_set(err, "dfm_laplacian_nnz: mesh is NULL");
    double *mass = malloc(sizeof(double) * (size_t)mesh->m.nv);
    if (!mass) return dfm_error_set(err, "dfm_laplacian_nnz: out of memory (%d vertices)", mesh->m.nv);
    SparseD L;
    int rc = laplacian(&L, mass, &mesh->m, err);
    int nnz = rc ? -1 : L.nnz;
    sparse_free(&L);
    free(mass);
    return nnz;
}

DFM_API int dfm_laplacian(int *row_ptr, int *cols, double *vals, double *mass, const DfmMesh *mesh, DfmError *err) {
    if (!row_ptr || !cols || !vals || !mass || !mesh) return dfm_error_set(err, "dfm_laplacian: a NULL argument");
    SparseD L;
    if (laplacian(&L, mass, &mesh->m, err)) return -1;
    memcpy(row_ptr, L.rowptr, sizeof(int) * ((size_t)L.rows + 1));
    memcpy(cols, L.colind, sizeof(int) * (size_t)L.nnz);
    memcpy(vals, L.val, sizeof(double) * (size_t)L.nnz);
    sparse_free(&L);
    return 0;
}

DFM_API int dfm_eigenbasis(double *evals, double *evecs, double *mass, const DfmMesh *mesh, int k, DfmError *err) {
    if (!evals || !evecs || !mesh) return dfm_error_set(err, "dfm_eigenbasis: evals, evecs and mesh must not be NULL");
    const int nv = mesh->m.nv;
    if (k < 1 || k >= nv)
        return dfm_error_set(err, "dfm_eigenbasis: k = %d eigenpairs of a mesh with %d vertices: need 1 <= k < V", k,
                             nv);
    double *m = malloc(sizeof(double) * (size_t)nv);
    if (!m) return dfm_error_set(err, "dfm_eigenbasis: out of memory (%d vertices)", nv);
    SparseD L;
    int rc = laplacian(&L, m, &mesh->m, err);
    if (!rc) rc = geom_eigs(&L, m, k, 0, evals, evecs, err);
    if (!rc && mass) memcpy(mass, m, sizeof(double) * (size_t)nv);
    sparse_free(&L);
    free(m);
    return rc ? -1 : 0;
}
