// Test helper shared by the functional-map tests: an asymmetric closed mesh with its
// spectrum, and a vertex-permuted copy with its own eigensolve (include after cmocka.h).
#ifndef DFM_TESTS_FMAP_BLOB_MESH_H
#define DFM_TESTS_FMAP_BLOB_MESH_H

#include <stdlib.h>
#include <string.h>

#include "core/rng.h"
#include "geom/eigen.h"
#include "geom/laplacian.h"
#include "geom/mesh_normalize.h"
#include "geom/shapes.h"

#define BLOB_KEIG 40

typedef struct BlobShape {
    Mesh m;
    double *mass, *evals, *evecs;  // (V), (BLOB_KEIG), (V, BLOB_KEIG) M-orthonormal
} BlobShape;

static void blob_spectrum(BlobShape *s) {
    DfmError err;
    dfm_error_clear(&err);
    SparseD L;
    int nv = s->m.nv;
    s->mass = malloc(sizeof(double) * nv);
    s->evals = malloc(sizeof(double) * BLOB_KEIG);
    s->evecs = malloc(sizeof(double) * (size_t)nv * BLOB_KEIG);
    if (geom_cotan_laplacian(&s->m, &L, s->mass, &err) != 0) fail_msg("%s", err.msg);
    if (geom_eigs(&L, s->mass, BLOB_KEIG, 0, s->evals, s->evecs, &err) != 0) fail_msg("%s", err.msg);
    sparse_free(&L);
}

static void blob_free(BlobShape *s) {
    mesh_free(&s->m);
    free(s->mass), free(s->evals), free(s->evecs);
}

// An icosphere (642 vertices) bent into an asymmetric blob (no symmetry, so the eigenvalues
// are simple), unit area; `bend` changes the shape (0.3 and 0.6 are clearly different).
static void blob_make(BlobShape *s, double bend) {
    DfmError err;
    dfm_error_clear(&err);
    if (shapes_icosphere(&s->m, 3, 1.0, &err) != 0) fail_msg("%s", err.msg);
    for (int v = 0; v < s->m.nv; v++) {
        double *p = s->m.verts + 3 * v, x = p[0], y = p[1], z = p[2];
        p[0] = x;
        p[1] = 1.3 * y + bend * x * x;
        p[2] = 1.7 * z + 0.1 * x * y + 0.05 * y * y * y;
    }
    if (mesh_normalize(&s->m, NULL, &err) != 0) fail_msg("%s", err.msg);
    blob_spectrum(s);
}

// y = x with its vertices permuted: vertex v of y is vertex perm[v] of x (perm (V) is filled
// from rng), with its own eigensolve.
static void blob_permuted_copy(BlobShape *y, const BlobShape *x, int *perm, Rng *rng) {
    int nv = x->m.nv;
    int *inv = malloc(sizeof(int) * nv);
    for (int v = 0; v < nv; v++) perm[v] = v;
    rng_shuffle_int(rng, perm, nv);
    for (int v = 0; v < nv; v++) inv[perm[v]] = v;
    if (mesh_copy(&y->m, &x->m) != 0) fail_msg("mesh_copy failed");
    for (int v = 0; v < nv; v++) memcpy(y->m.verts + 3 * v, x->m.verts + 3 * perm[v], 3 * sizeof(double));
    for (int f = 0; f < 3 * y->m.nf; f++) y->m.faces[f] = inv[x->m.faces[f]];
    free(inv);
    blob_spectrum(y);
}

#endif
