// The per-target geodesic table of eval.h, by the heat method (geom/heat_geodesics.h).
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "fmap/eval.h"
#include "geom/heat_geodesics.h"
#include "geom/laplacian.h"
#include "geom/mesh_normalize.h"

int fmap_geo_table_build(FmapGeoTable *tab, const Mesh *m, const int *sources, int n, DfmError *err) {
    memset(tab, 0, sizeof *tab);
    const int nv = m->nv;
    if (n < 1) return dfm_error_set(err, "fmap_geo_table_build: no source vertices");
    int *ids = malloc(sizeof(int) * (size_t)n);  // distinct sources, in first-seen order
    char *seen = calloc((size_t)nv, 1);
    double *mass = malloc(sizeof(double) * (size_t)nv);
    if (!ids || !seen || !mass) {
        free(ids), free(seen), free(mass);
        return dfm_error_set(err, "fmap_geo_table_build: out of memory");
    }
    int ns = 0;
    for (int i = 0; i < n; i++) {
        if (sources[i] < 0 || sources[i] >= nv) {
            int bad = sources[i];
            free(ids), free(seen), free(mass);
            return dfm_error_set(err, "fmap_geo_table_build: source %d is vertex %d, outside [0, %d)", i, bad, nv);
        }
        if (!seen[sources[i]]) seen[sources[i]] = 1, ids[ns++] = sources[i];
    }
    free(seen);
    SparseD L = {0};
    HeatGeodesics *hg = NULL;
    // Sources in blocks of 32 per thread (heat_geodesics solves 32 at a time, one block per
    // thread; at least 2, at most 8 such): the solver's output (BLOCK, V) in double, converted
    // into the table's own rows, which are filled in place (a block of 256 and a copy of the
    // whole table cost 2 + 4 GB more at 1M vertices and 1,000 sources).
    const int threads = omp_get_max_threads();
    const int BLOCK = 32 * (threads < 2 ? 2 : threads > 8 ? 8 : threads);
    double *d = malloc(sizeof(double) * (size_t)BLOCK * (size_t)nv);  // (BLOCK, V)
    tab->row_of = malloc(sizeof(int) * (size_t)nv);
    tab->dist = malloc(sizeof(float) * (size_t)ns * nv);  // (ns, V)
    int rc = -1;
    if (!d || !tab->row_of || !tab->dist) {
        dfm_error_set(err, "fmap_geo_table_build: out of memory for %d x %d distances", ns, nv);
        goto done;
    }
    for (int v = 0; v < nv; v++) tab->row_of[v] = -1;
    for (int r = 0; r < ns; r++) tab->row_of[ids[r]] = r;  // distinct by construction
    if (geom_cotan_laplacian(m, &L, mass, err)) goto done;
    hg = heat_geodesics_init(m, &L, mass, err);
    if (!hg) goto done;
    const double sqrt_area = sqrt(mesh_area(m));
    for (int r0 = 0; r0 < ns; r0 += BLOCK) {
        int nb = ns - r0 < BLOCK ? ns - r0 : BLOCK;
        if (heat_geodesics_distances(hg, ids + r0, nb, d, err)) goto done;
        for (size_t e = 0; e < (size_t)nb * nv; e++) tab->dist[(size_t)r0 * nv + e] = (float)(d[e] / sqrt_area);
    }
    tab->nv = nv;
    tab->nsrc = ns;
    tab->sqrt_area = sqrt_area;
    rc = 0;
done:
    heat_geodesics_free(hg);
    sparse_free(&L);
    free(ids), free(mass), free(d);
    if (rc) fmap_geo_table_free(tab);
    return rc;
}
