// Example: the Laplace-Beltrami eigenbasis of a mesh and its heat kernel signature.
//
//   eigen_hks MESH [K]
//
// Prints the first eigenvalues and, for vertex 0, the HKS at the 16 default times (the mesh
// is first scaled to unit area, dfm's units). Build against an installed libdfm:
//   cc eigen_hks.c $(pkg-config --cflags --libs dfm)
#include <stdio.h>
#include <stdlib.h>

#include <dfm/dfm.h>

int main(int argc, char **argv) {
    if (argc != 2 && argc != 3) {
        fprintf(stderr, "usage: %s MESH [K]\n", argv[0]);
        return 2;
    }
    const int k = argc == 3 ? atoi(argv[2]) : 50, nt = 16;
    DfmError err = {0};
    DfmMesh *mesh = dfm_mesh_read(argv[1], &err);
    if (!mesh || dfm_mesh_normalize(mesh, &err)) {
        fprintf(stderr, "eigen_hks: %s\n", err.msg);
        dfm_mesh_free(mesh);
        return 1;
    }
    const int nv = dfm_mesh_num_vertices(mesh);
    double *evals = malloc(sizeof(double) * (size_t)(k > 0 ? k : 1));
    double *evecs = malloc(sizeof(double) * (size_t)nv * (size_t)(k > 0 ? k : 1));
    double *hks = malloc(sizeof(double) * (size_t)nv * nt);
    int rc = !evals || !evecs || !hks || dfm_eigenbasis(evals, evecs, NULL, mesh, k, &err) ||
             dfm_hks(hks, evals, evecs, nv, k, NULL, nt, &err);
    if (rc) {
        fprintf(stderr, "eigen_hks: %s\n", err.failed ? err.msg : "out of memory");
    } else {
        printf("%s: %d vertices, area %.6g, %d eigenvalues:", argv[1], nv, dfm_mesh_area(mesh), k);
        for (int i = 0; i < k && i < 8; i++) printf(" %.6g", evals[i]);
        printf("%s\nHKS of vertex 0:", k > 8 ? " ..." : "");
        for (int t = 0; t < nt; t++) printf(" %.6g", hks[t]);
        printf("\n");
    }
    free(evals), free(evecs), free(hks);
    dfm_mesh_free(mesh);
    return rc;
}
