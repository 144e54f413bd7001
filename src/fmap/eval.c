// Geodesic-error evaluation, PCK curves, CSV and table output (see eval.h).
#include "fmap/eval.h"

#include "core/atomic_file.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int fmap_geo_table_from_rows(FmapGeoTable *tab, int nv, const int *src_ids, int nsrc,
                             const float *dist_rows, double sqrt_area, DfmError *err) {
    memset(tab, 0, sizeof *tab);
    if (nv < 1 || nsrc < 1 || !(sqrt_area > 0))
        return dfm_error_set(err, "fmap_geo_table: bad sizes nv=%d nsrc=%d sqrt_area=%g", nv, nsrc, sqrt_area);
    tab->row_of = malloc(sizeof(int) * (size_t)nv);
    tab->dist = malloc(sizeof(float) * (size_t)nsrc * nv);
    if (!tab->row_of || !tab->dist) {
        fmap_geo_table_free(tab);
        return dfm_error_set(err, "fmap_geo_table: out of memory (%d x %d distances)", nsrc, nv);
    }
    for (int v = 0; v < nv; v++) tab->row_of[v] = -1;
    for (int r = 0; r < nsrc; r++) {
        if (src_ids[r] < 0 || src_ids[r] >= nv || tab->row_of[src_ids[r]] >= 0) {
            int bad = src_ids[r];
            fmap_geo_table_free(tab);
            return dfm_error_set(err, "fmap_geo_table: source %d is vertex %d: out of [0, %d) or repeated", r,
                                 bad, nv);
        }
        tab->row_of[src_ids[r]] = r;
    }
    memcpy(tab->dist, dist_rows, sizeof(float) * (size_t)nsrc * nv);
    tab->nv = nv;
    tab->nsrc = nsrc;
    tab->sqrt_area = sqrt_area;
    return 0;
}

void fmap_geo_table_free(FmapGeoTable *tab) {
    if (!tab) return;
    free(tab->row_of);
    free(tab->dist);
    memset(tab, 0, sizeof *tab);
}

int fmap_eval_pair(double *errors, double *mean_x100, const int *p2p_xy, int nv_x, const int *gt_x,
                   const int *gt_y, int n, const FmapGeoTable *tab, DfmError *err) {
    if (n < 1) return dfm_error_set(err, "fmap_eval_pair: no ground-truth points (n=%d)", n);
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        int vx = gt_x[i], vy = gt_y[i];
        if (vx < 0 || vx >= nv_x)
            return dfm_error_set(err, "fmap_eval_pair: ground truth %d names source vertex %d, outside [0, %d)", i,
                                 vx, nv_x);
        if (vy < 0 || vy >= tab->nv || tab->row_of[vy] < 0)
            return dfm_error_set(err,
                                 "fmap_eval_pair: ground truth %d names target vertex %d, which is not a "
                                 "source of the geodesic table (V=%d): build the table from gt_y",
                                 i, vy, tab->nv);
        int pred = p2p_xy[vx];
        if (pred < 0 || pred >= tab->nv)
            return dfm_error_set(err, "fmap_eval_pair: the map sends source vertex %d to %d, outside [0, %d)", vx,
                                 pred, tab->nv);
        double e = tab->dist[(size_t)tab->row_of[vy] * tab->nv + pred];
        if (errors) errors[i] = e;
        sum += e;
    }
    if (mean_x100) *mean_x100 = 100.0 * sum / n;
    return 0;
}

int fmap_gt_pointmap(int *p2p_xy, int nv_x, const int *gt_x, const int *gt_y, int n, int nv_y,
                     DfmError *err) {
    if (n < 1) return dfm_error_set(err, "fmap_gt_pointmap: no ground-truth points");
    for (int i = 0; i < n; i++) {
        if (gt_x[i] < 0 || gt_x[i] >= nv_x || gt_y[i] < 0 || gt_y[i] >= nv_y)
            return dfm_error_set(err, "fmap_gt_pointmap: correspondence %d (%d -> %d) outside [0, %d) x [0, %d)", i,
                                 gt_x[i], gt_y[i], nv_x, nv_y);
    }
    for (int v = 0; v < nv_x; v++) p2p_xy[v] = gt_y[0];
    for (int i = 0; i < n; i++) p2p_xy[gt_x[i]] = gt_y[i];
    return 0;
}

int fmap_best_vertex_map(int *p2p_xy, int nv_x, const int *gt_x, const int *gt_y, int n, const FmapGeoTable *tab,
                         DfmError *err) {
    if (n < 1) return dfm_error_set(err, "fmap_best_vertex_map: no ground-truth points");
    for (int i = 0; i < n; i++) {
        if (gt_x[i] < 0 || gt_x[i] >= nv_x || gt_y[i] < 0 || gt_y[i] >= tab->nv)
            return dfm_error_set(err, "fmap_best_vertex_map: correspondence %d (%d -> %d) outside [0, %d) x [0, %d)",
                                 i, gt_x[i], gt_y[i], nv_x, tab->nv);
        if (tab->row_of[gt_y[i]] < 0)
            return dfm_error_set(err, "fmap_best_vertex_map: target vertex %d is not a source of the geodesic table",
                                 gt_y[i]);
    }
    // The points grouped by source vertex (counting sort): points of vertex v are
    // order[start[v] .. start[v + 1]).
    int *start = calloc((size_t)nv_x + 1, sizeof *start);
    int *order = malloc((size_t)n * sizeof *order);
    double *acc = malloc((size_t)tab->nv * sizeof *acc);  // (V_y) summed distances of one group
    if (!start || !order || !acc) {
        free(start), free(order), free(acc);
        return dfm_error_set(err, "fmap_best_vertex_map: out of memory");
    }
    for (int i = 0; i < n; i++) start[gt_x[i] + 1]++;
    for (int v = 0; v < nv_x; v++) start[v + 1] += start[v];
    int *fill = malloc((size_t)nv_x * sizeof *fill);
    if (!fill) {
        free(start), free(order), free(acc);
        return dfm_error_set(err, "fmap_best_vertex_map: out of memory");
    }
    memcpy(fill, start, (size_t)nv_x * sizeof *fill);
    for (int i = 0; i < n; i++) order[fill[gt_x[i]]++] = i;
    free(fill);
    for (int v = 0; v < nv_x; v++) {
        int a = start[v], b = start[v + 1];
        p2p_xy[v] = gt_y[0];
        if (a == b) continue;
        bool one_partner = true;
        for (int q = a + 1; q < b && one_partner; q++) one_partner = gt_y[order[q]] == gt_y[order[a]];
        if (one_partner) {  // every point of v agrees: its partner costs 0
            p2p_xy[v] = gt_y[order[a]];
            continue;
        }
        for (int u = 0; u < tab->nv; u++) acc[u] = 0;
        for (int q = a; q < b; q++) {
            const float *row = tab->dist + (size_t)tab->row_of[gt_y[order[q]]] * tab->nv;
            for (int u = 0; u < tab->nv; u++) acc[u] += row[u];
        }
        int best = 0;
        for (int u = 1; u < tab->nv; u++)
            if (acc[u] < acc[best]) best = u;
        p2p_xy[v] = best;
    }
    free(start), free(order), free(acc);
    return 0;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void fmap_pck(double *pck, const double *errors, long n, const double *thresholds, int nt) {
    // Sort a copy once, then each threshold is a binary search (n up to 190 × 5000).
    double *s = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    if (!s || n <= 0) {
        for (int t = 0; t < nt; t++) pck[t] = s ? 0.0 : NAN;
        free(s);
        return;
    }
    memcpy(s, errors, sizeof(double) * (size_t)n);
    qsort(s, (size_t)n, sizeof(double), cmp_double);
    for (int t = 0; t < nt; t++) {
        long lo = 0, hi = n;  // first index with s[idx] > threshold
        while (lo < hi) {
            long mid = lo + (hi - lo) / 2;
            if (s[mid] <= thresholds[t]) lo = mid + 1;
            else hi = mid;
        }
        pck[t] = (double)lo / (double)n;
    }
    free(s);
}

void fmap_pck_thresholds(double *thresholds, int nt, double t_max) {
    for (int t = 0; t < nt; t++) thresholds[t] = nt > 1 ? t_max * t / (nt - 1) : t_max;
}

void fmap_eval_summarize(FmapEvalSummary *s, const FmapPairResult *pairs, int n_pairs) {
    memset(s, 0, sizeof *s);
    s->n_pairs = n_pairs;
    if (n_pairs < 1) {
        s->mean_x100 = s->median_x100 = s->min_x100 = s->max_x100 = s->sym_aware_mean_x100 = NAN;
        return;
    }
    double *v = malloc(sizeof(double) * (size_t)n_pairs);
    double sum = 0, sec = 0;
    s->min_x100 = INFINITY;
    s->max_x100 = -INFINITY;
    for (int i = 0; i < n_pairs; i++) {
        double e = pairs[i].err_x100;
        sum += e;
        sec += pairs[i].seconds;
        if (e < s->min_x100) s->min_x100 = e;
        if (e > s->max_x100) s->max_x100 = e;
        if (v) v[i] = e;
    }
    s->mean_x100 = sum / n_pairs;
    s->mean_seconds = sec / n_pairs;
    double sym_sum = 0;
    for (int i = 0; i < n_pairs; i++)
        if (pairs[i].has_sym) {
            double e = pairs[i].err_x100, m = pairs[i].sym_x100;
            s->n_sym++;
            if (m < e) s->n_flipped++;
            sym_sum += m < e ? m : e;
        }
    s->sym_aware_mean_x100 = s->n_sym ? sym_sum / s->n_sym : NAN;
    if (v) {
        qsort(v, (size_t)n_pairs, sizeof(double), cmp_double);
        s->median_x100 = n_pairs % 2 ? v[n_pairs / 2] : 0.5 * (v[n_pairs / 2 - 1] + v[n_pairs / 2]);
    } else {
        s->median_x100 = NAN;
    }
    free(v);
}

// Both CSV writers go through core/atomic_file.h: the commit reports any failed fprintf
// (the stream's error flag), so the loops need no per-line checks.
int fmap_eval_write_pairs_csv(const char *path, const FmapPairResult *pairs, int n_pairs, DfmError *err) {
    AtomicFile af;
    if (atomic_file_open(&af, path, "w", err)) return -1;
    bool any_sym = false;
    for (int i = 0; i < n_pairs; i++) any_sym |= pairs[i].has_sym;
    fprintf(af.f, "source,target,error_x100,seconds%s\n", any_sym ? ",error_sym_x100" : "");
    for (int i = 0; i < n_pairs; i++) {
        fprintf(af.f, "%s,%s,%.6f,%.6f", pairs[i].src, pairs[i].tgt, pairs[i].err_x100, pairs[i].seconds);
        if (any_sym && pairs[i].has_sym) fprintf(af.f, ",%.6f", pairs[i].sym_x100);
        else if (any_sym) fprintf(af.f, ",");
        fprintf(af.f, "\n");
    }
    return atomic_file_commit(&af, err);
}

int fmap_eval_write_pck_csv(const char *path, const double *thresholds, const double *pck, int nt,
                            DfmError *err) {
    AtomicFile af;
    if (atomic_file_open(&af, path, "w", err)) return -1;
    fprintf(af.f, "threshold,pck\n");
    for (int t = 0; t < nt; t++) fprintf(af.f, "%.6f,%.6f\n", thresholds[t], pck[t]);
    return atomic_file_commit(&af, err);
}

void fmap_eval_print_table(FILE *f, const char *title, const FmapEvalSummary *s,
                           const double *thresholds, const double *pck, int nt) {
    fprintf(f, "%s\n", title ? title : "evaluation");
    fprintf(f, "  %-26s %d\n", "pairs", s->n_pairs);
    fprintf(f, "  %-26s %.3f\n", "mean geodesic error x100", s->mean_x100);
    fprintf(f, "  %-26s %.3f\n", "median pair x100", s->median_x100);
    fprintf(f, "  %-26s %.3f / %.3f\n", "min / max pair x100", s->min_x100, s->max_x100);
    if (s->mean_seconds > 0) fprintf(f, "  %-26s %.4f\n", "seconds per pair", s->mean_seconds);
    if (s->n_sym > 0) {
        fprintf(f, "  %-26s %d of %d (closer to the mirrored ground truth)\n", "left-right flipped pairs",
                s->n_flipped, s->n_sym);
        fprintf(f, "  %-26s %.3f (mirror images counted as correct)\n", "symmetry-aware mean x100",
                s->sym_aware_mean_x100);
    }
    if (pck && thresholds && nt > 0) {
        static const double show[] = {0.0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25};
        fprintf(f, "  PCK:");
        for (size_t k = 0; k < sizeof show / sizeof show[0]; k++) {
            int best = 0;  // nearest available threshold
            for (int t = 1; t < nt; t++)
                if (fabs(thresholds[t] - show[k]) < fabs(thresholds[best] - show[k])) best = t;
            fprintf(f, "  @%.3f=%.3f", thresholds[best], pck[best]);
        }
        fprintf(f, "\n");
    }
}
