// bench/run fmap_floor [--data DIR] [--split test|val] [--k 30,50,80,128] [--max-pairs N]:
// the floor of a point map taken from a k × k functional map, on a dataset's pairs.
//
// Every model of dfm (and of GeomFmaps, WTFM, ...) that reads its point map off C (the nearest
// neighbour of Φ_y rows among Φ_x Cᵀ rows, fmap_pointmap_from_C) can be no better than the
// point map of the ground-truth C at the same k: C_gt = pinv(Φ_y[gt_y]) Φ_x[gt_x]
// (fmap_gt_from_correspondences, the target of the supervised loss), whose map loses every
// detail above the k-th eigenfunction. This prints that floor per k, with the field's protocol
// (mean geodesic error ×100 of the map src → tgt over the ground-truth points, heat-method
// geodesics on the target divided by √area: exactly dfm eval's numbers), beside the
// ground-truth vertex map itself (the floor of any map, not 0 because the ground truth names
// a template point's nearest vertex). The ratio printed is floor(k) / floor(vertex map).
//
// Pairs: all i < j of the test list (--split test, the default) or of the validation shapes
// (--split val: the last 10 of FAUST_r's train.txt, the last 6 of SMAL_r's). Operators come
// from the operator cache (K = the largest k), as dfm eval's.
// Last line: "bench fmap_floor: pairs=N gt_map=… k<k>=… k<k>_ratio=… …".
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_util.h"
#include "core/error.h"
#include "fmap/eval.h"
#include "fmap/fmap_gt.h"
#include "fmap/pointmap.h"
#include "geom/op_cache.h"
#include "geom/shape_prepare.h"
#include "geom/vts_io.h"

#define MAX_SHAPES 64
#define MAX_K BENCH_LIST_MAX

typedef struct Shape {
    char name[BENCH_NAME_LEN];
    Mesh mesh;
    Operators ops;  // spectrum at K
    int *gt, n_gt;  // (n_gt) 0-based ids from the .vts
    FmapGeoTable geo;
} Shape;

int main(int argc, char **argv) {
    const char *data_root = getenv("DFM_DATA");
    char data[1024];
    snprintf(data, sizeof data, "%s/FAUST_r", data_root && *data_root ? data_root : "../shared/data");
    const char *data_arg = NULL;
    bool val = false;
    BenchIntList kl = {.v = {30, 50, 80, 128}, .n = 4, .lo = 2, .hi = 1000};
    int max_pairs = 0;
    const CliOption options[] = {
        {"data", 0, CLI_STRING, &data_arg, "DIR", "the dataset (default $DFM_DATA/FAUST_r, else ../shared/data/FAUST_r)",
         .what = "a dataset directory"},
        {"split", 0, CLI_CALL, &val, "SPLIT",
         "test: all pairs i < j of the test list (default); val: of the validation shapes\n"
         "(the last 10 of FAUST_r's train.txt, the last 6 of SMAL_r's)", .call = bench_split_option, .what = "test or val"},
        {"k", 0, CLI_CALL, &kl, "K1,K2,...", "the map sizes (default 30,50,80,128)", .call = bench_int_list_option,
         .what = "up to 16 comma-separated integers in [2, 1000]"},
        {"max-pairs", 0, CLI_INT, &max_pairs, "N", "at most N pairs (default 0: all)", .lo = 0, .hi = 1e6},
    };
    int prc = bench_parse_options("fmap_floor", "[--data DIR] [--split test|val] [--k K1,K2,...] [--max-pairs N]",
                                  "The floor of a point map read off a k x k functional map: the map of the ground-truth C.",
                                  options, BENCH_N_OPTIONS(options), argc, argv);
    if (prc != CLI_CONTINUE) return prc;
    if (data_arg && snprintf(data, sizeof data, "%s", data_arg) >= (int)sizeof data) {
        fprintf(stderr, "bench fmap_floor: --data: the path is longer than %zu bytes\n", sizeof data - 1);
        return 2;
    }
    const int *ks = kl.v, nk = kl.n;
    int K = 0;
    for (int i = 0; i < nk; i++) K = ks[i] > K ? ks[i] : K;
    char list[1200];
    snprintf(list, sizeof list, "%s/%s", data, val ? "train.txt" : "test.txt");
    static char names[MAX_SHAPES][BENCH_NAME_LEN];
    int last = val ? (strstr(data, "SMAL") ? 6 : 10) : 0;
    int ns = bench_read_names(names, MAX_SHAPES, list, last);
    if (ns < 2) {
        fprintf(stderr, "bench fmap_floor: %s: cannot read at least 2 shape names (set --data or DFM_DATA)\n", list);
        return 1;
    }
    Shape *sh = calloc((size_t)ns, sizeof *sh);
    OpCacheConfig cache;
    op_cache_default_config(&cache);
    DfmError err = {0};
    for (int s = 0; s < ns; s++) {
        char p[1500];
        memcpy(sh[s].name, names[s], sizeof sh[s].name);
        if (snprintf(p, sizeof p, "%s/off/%s.off", data, names[s]) >= (int)sizeof p) {
            dfm_error_set(&err, "%s: path too long", names[s]);
            goto fail;
        }
        ShapeOpsInfo info;
        if (geom_shape_read(&sh[s].mesh, NULL, p, &err) ||
            geom_shape_operators(&sh[s].ops, &info, &sh[s].mesh,
                                 &(ShapeOpsOptions){.k = K, .cache = &cache, .parts = OPERATORS_SPECTRUM}, &err))
            goto fail;
        if (snprintf(p, sizeof p, "%s/corres/%s.vts", data, names[s]) >= (int)sizeof p) {
            dfm_error_set(&err, "%s: path too long", names[s]);
            goto fail;
        }
        if (vts_read(p, sh[s].mesh.nv, &sh[s].gt, &sh[s].n_gt, &err) ||
            fmap_geo_table_build(&sh[s].geo, &sh[s].mesh, sh[s].gt, sh[s].n_gt, &err))
            goto fail;
        fprintf(stderr, "\rshapes %d/%d", s + 1, ns);
    }
    fprintf(stderr, "\n");
    int np = ns * (ns - 1) / 2;
    if (max_pairs > 0 && max_pairs < np) np = max_pairs;
    double *err_k = calloc((size_t)np * (nk + 1), sizeof(double));  // (np, nk + 1): per k, then the vertex map
    int q = 0;
    for (int a = 0; a < ns && q < np; a++)
        for (int b = a + 1; b < ns && q < np; b++, q++) {
            Shape *x = &sh[a], *y = &sh[b];  // the map x → y, evaluated on y
            if (x->n_gt != y->n_gt) {
                dfm_error_set(&err, "%s and %s: ground truths of %d and %d points", x->name, y->name, x->n_gt, y->n_gt);
                goto fail;
            }
            int *p2p = malloc(sizeof(int) * (size_t)x->mesh.nv);  // (V_x) x → y
            FmapBasis bx = {x->ops.nv, x->ops.k, x->ops.evecs, x->ops.mass, x->ops.evals};
            FmapBasis by = {y->ops.nv, y->ops.k, y->ops.evecs, y->ops.mass, y->ops.evals};
            for (int t = 0; t < nk; t++) {
                int k = ks[t];
                double *c_yx = malloc(sizeof(double) * (size_t)k * k);  // (k, k): coefficients on y → on x
                int rc = fmap_gt_from_correspondences(c_yx, y->ops.evecs, y->ops.nv, y->ops.k, k, x->ops.evecs,
                                                      x->ops.nv, x->ops.k, k, y->gt, x->gt, x->n_gt, &err) ||
                         fmap_pointmap_from_C(p2p, c_yx, k, k, &by, &bx, &err) ||
                         fmap_eval_pair(NULL, &err_k[(size_t)q * (nk + 1) + t], p2p, x->mesh.nv, x->gt, y->gt,
                                        x->n_gt, &y->geo, &err);
                free(c_yx);
                if (rc) {
                    free(p2p);
                    goto fail;
                }
            }
            if (fmap_gt_pointmap(p2p, x->mesh.nv, x->gt, y->gt, x->n_gt, y->mesh.nv, &err) ||
                fmap_eval_pair(NULL, &err_k[(size_t)q * (nk + 1) + nk], p2p, x->mesh.nv, x->gt, y->gt, x->n_gt,
                               &y->geo, &err)) {
                free(p2p);
                goto fail;
            }
            free(p2p);
            fprintf(stderr, "\rpairs %d/%d", q + 1, np);
        }
    fprintf(stderr, "\n");
    double mean[MAX_K + 1], med[MAX_K + 1];
    double *col = malloc(sizeof(double) * (size_t)np);
    for (int t = 0; t <= nk; t++) {
        double s = 0;
        for (int i = 0; i < np; i++) s += col[i] = err_k[(size_t)i * (nk + 1) + t];
        mean[t] = s / np;
        med[t] = bench_median(col, np);
    }
    printf("%s, %s pairs (%d), point map of the ground-truth functional map at k, mean geodesic error x100:\n", data,
           val ? "val" : "test", np);
    printf("  %-22s %8s %8s %8s\n", "map", "mean", "median", "ratio");
    for (int t = 0; t < nk; t++) printf("  C_gt, k = %-11d %8.3f %8.3f %8.2f\n", ks[t], mean[t], med[t], mean[t] / mean[nk]);
    printf("  %-22s %8.3f %8.3f %8.2f\n", "ground-truth vertex map", mean[nk], med[nk], 1.0);
    printf("bench fmap_floor: pairs=%d gt_map=%.3f", np, mean[nk]);
    for (int t = 0; t < nk; t++) printf(" k%d=%.3f k%d_ratio=%.2f", ks[t], mean[t], ks[t], mean[t] / mean[nk]);
    printf("\n");
    free(col);
    free(err_k);
    for (int s = 0; s < ns; s++) {
        mesh_free(&sh[s].mesh);
        geom_operators_free(&sh[s].ops);
        free(sh[s].gt);
        fmap_geo_table_free(&sh[s].geo);
    }
    free(sh);
    return 0;
fail:
    fprintf(stderr, "\nbench fmap_floor: %s\n", err.msg);
    return 1;
}
