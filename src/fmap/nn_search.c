// Exact nearest neighbours: brute force through blocked float GEMM with a double-precision
// re-ranking of the candidates, and the warm-started cluster search (see nn_search.h).
#include "fmap/nn_search.h"

#include "fmap/nn_dist.h"

#include <cblas.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>


// Tile sizes: a (NN_BQ, NN_BR) float tile of scores is 256 KB, so it stays in L2 between
// the GEMM that writes it and the argmin pass that reads it.
enum { NN_BQ = 128, NN_BR = 512 };

int fmap_nn_search(int *nn, double *dist2, const double *query, int nq, int ldq,
                   const double *ref, int nr, int ldr, int dim, DfmError *err) {
    if (nq < 1 || nr < 1 || dim < 1 || ldq < dim || ldr < dim)
        return dfm_error_set(err,
                             "fmap_nn_search: bad sizes nq=%d nr=%d dim=%d ldq=%d ldr=%d "
                             "(need nq, nr, dim >= 1 and ld >= dim)",
                             nq, nr, dim, ldq, ldr);
    // Augmented float rows: query [q, 1] and reference [−2 r, ‖r‖²], so that one GEMM gives
    // the score s_j = ‖r_j‖² − 2 q·r_j = ‖q − r_j‖² − ‖q‖² directly.
    const int da = dim + 1;
    float *qf = malloc(sizeof(float) * (size_t)nq * da);    // (nq, dim + 1)
    float *rf = malloc(sizeof(float) * (size_t)nr * da);    // (nr, dim + 1)
    double *qn = malloc(sizeof(double) * (size_t)nq);       // (nq) ‖query_i‖
    if (!qf || !rf || !qn) {
        free(qf), free(rf), free(qn);
        return dfm_error_set(err, "fmap_nn_search: out of memory for %d x %d queries / %d refs", nq,
                             dim, nr);
    }
    // Conversion to float, norms, and a finiteness check in the same pass.
    int bad_q = -1, bad_r = -1;
    double bmax2 = 0.0;
    for (int j = 0; j < nr; j++) {
        double s = 0.0;
        for (int t = 0; t < dim; t++) {
            double v = ref[(size_t)j * ldr + t];
            s += v * v;
            rf[(size_t)j * da + t] = (float)(-2.0 * v);
        }
        if (!isfinite(s) && bad_r < 0) bad_r = j;
        rf[(size_t)j * da + dim] = (float)s;
        if (s > bmax2) bmax2 = s;
    }
    for (int i = 0; i < nq; i++) {
        double s = 0.0;
        for (int t = 0; t < dim; t++) {
            double v = query[(size_t)i * ldq + t];
            s += v * v;
            qf[(size_t)i * da + t] = (float)v;
        }
        if (!isfinite(s) && bad_q < 0) bad_q = i;
        qf[(size_t)i * da + dim] = 1.0f;
        qn[i] = sqrt(s);
    }
    if (bad_q >= 0 || bad_r >= 0 || !(bmax2 < 1e30)) {
        free(qf), free(rf), free(qn);
        if (bad_q >= 0)
            return dfm_error_set(err, "fmap_nn_search: query row %d is not finite (NaN/Inf in the embedding)", bad_q);
        if (bad_r >= 0)
            return dfm_error_set(err, "fmap_nn_search: reference row %d is not finite (NaN/Inf in the embedding)", bad_r);
        return dfm_error_set(err, "fmap_nn_search: reference rows too large for float scores (|b|^2 = %g)", bmax2);
    }
    const double bmax = sqrt(bmax2);
    // Rounding bound on a float score s̃_j (a float dot of length dim + 1 of the augmented
    // rows) against the exact s_j = ‖b_j‖² − 2 a·b_j, u = 2⁻²⁴: inputs rounded to float
    // 4u‖a‖‖b‖ + u‖b‖²; the dot (dim + 1)·u·(2‖a‖‖b‖ + ‖b‖²). Total
    // u((2 dim + 6)‖a‖‖b‖ + (dim + 2)‖b‖²), times 1.5 for second-order terms. Any j with
    // s̃_j ≤ min s̃ + 2·bound may be the true nearest, and is re-ranked exactly.
    const double u = (double)FLT_EPSILON * 0.5;
    int n_qblocks = (nq + NN_BQ - 1) / NN_BQ;
    int failed = 0;

#pragma omp parallel
    {
        float *tile = malloc(sizeof(float) * NN_BQ * NN_BR);  // (BQ, BR) scores
        if (!tile) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(dynamic, 1)
        for (int qb = 0; qb < n_qblocks; qb++) {
            if (!tile) continue;
            int q0 = qb * NN_BQ;
            int bq = nq - q0 < NN_BQ ? nq - q0 : NN_BQ;
            float best_f[NN_BQ];   // best float score so far per query row
            double best_d[NN_BQ];  // best exact distance among re-ranked candidates
            int best_j[NN_BQ];
            double tol[NN_BQ];
            for (int i = 0; i < bq; i++) {
                best_f[i] = FLT_MAX;
                best_d[i] = DBL_MAX;
                best_j[i] = -1;
                double e = 1.5 * u * ((2.0 * dim + 6.0) * qn[q0 + i] * bmax + (dim + 2.0) * bmax2);
                tol[i] = 2.0 * e;
            }
            for (int r0 = 0; r0 < nr; r0 += NN_BR) {
                int br = nr - r0 < NN_BR ? nr - r0 : NN_BR;
                // tile = Q_blk R_blkᵀ (bq, br)
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, bq, br, da, 1.0f,
                            qf + (size_t)q0 * da, da, rf + (size_t)r0 * da, da, 0.0f, tile,
                            NN_BR);
                for (int i = 0; i < bq; i++) {
                    const float *row = tile + (size_t)i * NN_BR;
                    float m = FLT_MAX;
#pragma omp simd reduction(min : m)
                    for (int j = 0; j < br; j++) m = row[j] < m ? row[j] : m;
                    float cut_base = m < best_f[i] ? m : best_f[i];
                    if ((double)m > (double)cut_base + tol[i]) continue;  // nothing close here
                    double cut = (double)cut_base + tol[i];
                    const double *a = query + (size_t)(q0 + i) * ldq;
                    for (int j = 0; j < br; j++) {
                        if ((double)row[j] > cut) continue;
                        double d = row_dist2(a, ref + (size_t)(r0 + j) * ldr, dim);
                        if (d < best_d[i]) best_d[i] = d, best_j[i] = r0 + j;
                    }
                    best_f[i] = cut_base;
                }
            }
            for (int i = 0; i < bq; i++) {
                nn[q0 + i] = best_j[i];
                if (dist2) dist2[q0 + i] = best_d[i];
            }
        }
        free(tile);
    }
    free(qf), free(rf), free(qn);
    if (failed) return dfm_error_set(err, "fmap_nn_search: out of memory for the score tiles");
    for (int i = 0; i < nq; i++)
        if (nn[i] < 0)
            return dfm_error_set(err, "fmap_nn_search: no neighbour found for query %d (non-finite scores)", i);
    return 0;
}


void fmap_nn_clusters_free(FmapNNClusters *cl) {
    if (!cl) return;
    free(cl->order), free(cl->start), free(cl->label);
    memset(cl, 0, sizeof *cl);
}

int fmap_nn_clusters_build(FmapNNClusters *cl, const double *pts, int n, int ld, int dim, int m,
                           DfmError *err) {
    memset(cl, 0, sizeof *cl);
    if (n < 1 || dim < 1 || ld < dim || m < 1 || m > n)
        return dfm_error_set(err, "fmap_nn_clusters_build: bad sizes n=%d dim=%d ld=%d m=%d (need 1 <= m <= n)", n,
                             dim, ld, m);
    for (int v = 0; v < n; v++) {
        double s = 0.0;
        for (int t = 0; t < dim; t++) s += pts[(size_t)v * ld + t] * pts[(size_t)v * ld + t];
        if (!isfinite(s)) return dfm_error_set(err, "fmap_nn_clusters_build: row %d is not finite", v);
    }
    double *mind = malloc(sizeof(double) * (size_t)n);  // (n) squared distance to the nearest seed
    cl->label = malloc(sizeof(int) * (size_t)n);
    cl->order = malloc(sizeof(int) * (size_t)n);
    cl->start = calloc((size_t)m + 1, sizeof(int));
    if (!mind || !cl->label || !cl->order || !cl->start) {
        free(mind);
        fmap_nn_clusters_free(cl);
        return dfm_error_set(err, "fmap_nn_clusters_build: out of memory (n=%d, m=%d)", n, m);
    }
    // Farthest-point seeds: each new seed is the point farthest from all previous ones, and
    // the labels follow the nearest seed (Voronoi cells) as they are added.
    int seed = 0, used = 0;
    for (int i = 0; i < m; i++) {
        const double *sp = pts + (size_t)seed * ld;
        double far = -1.0;
        int next = 0;
        for (int v = 0; v < n; v++) {
            // Only a distance below the current one matters (early exit: same labels).
            double d = row_dist2_bounded(pts + (size_t)v * ld, sp, dim, i == 0 ? INFINITY : mind[v]);
            if (i == 0 || d < mind[v]) mind[v] = d, cl->label[v] = i;
            if (mind[v] > far) far = mind[v], next = v;
        }
        used = i + 1;
        if (!(far > 0.0)) break;  // every point coincides with a seed: fewer clusters
        seed = next;
    }
    cl->n = n, cl->m = used;
    for (int v = 0; v < n; v++) cl->start[cl->label[v] + 1]++;
    for (int c = 0; c < used; c++) cl->start[c + 1] += cl->start[c];
    free(mind);
    // Counting sort by label: order lists each cluster's points in increasing index.
    int *fill = malloc(sizeof(int) * (size_t)used);  // (m) next free slot per cluster
    if (!fill) {
        fmap_nn_clusters_free(cl);
        return dfm_error_set(err, "fmap_nn_clusters_build: out of memory (m=%d)", m);
    }
    for (int c = 0; c < used; c++) fill[c] = cl->start[c];
    for (int v = 0; v < n; v++) cl->order[fill[cl->label[v]]++] = v;
    free(fill);
    return 0;
}

enum { NN_WARM_BQ = 64 };  // queries per block: one sgemm of their centroid scores

int fmap_nn_search_warm(int *nn, const double *query, int nq, int ldq, const double *ref, int nr, int ldr,
                        int dim, const FmapNNClusters *cl, const int *guess, FmapNNWarmStats *stats,
                        DfmError *err) {
    if (nq < 1 || nr < 1 || dim < 1 || ldq < dim || ldr < dim)
        return dfm_error_set(err,
                             "fmap_nn_search_warm: bad sizes nq=%d nr=%d dim=%d ldq=%d ldr=%d "
                             "(need nq, nr, dim >= 1 and ld >= dim)",
                             nq, nr, dim, ldq, ldr);
    if (!cl || cl->n != nr || cl->m < 1)
        return dfm_error_set(err, "fmap_nn_search_warm: clusters cover %d points, the references are %d",
                             cl ? cl->n : 0, nr);
    for (int i = 0; i < nq; i++)
        if (guess[i] < 0 || guess[i] >= nr)
            return dfm_error_set(err, "fmap_nn_search_warm: guess %d is %d, outside [0, %d)", i, guess[i], nr);
    for (int j = 0; j < nr; j++)
        if (!isfinite(row_norm2(ref + (size_t)j * ldr, dim)))
            return dfm_error_set(err, "fmap_nn_search_warm: reference row %d is not finite (NaN/Inf in the embedding)", j);
    for (int i = 0; i < nq; i++) {
        if (!isfinite(row_norm2(query + (size_t)i * ldq, dim)))
            return dfm_error_set(err, "fmap_nn_search_warm: query row %d is not finite (NaN/Inf in the embedding)", i);
    }
    const int m = cl->m, da = dim + 1;
    double *cen = calloc((size_t)m * dim, sizeof(double));   // (m, dim) centroids
    double *rad = malloc(sizeof(double) * (size_t)m);        // (m) radius of each cluster
    double *drc = malloc(sizeof(double) * (size_t)nr);       // (nr) ‖r − c‖, in cluster order
    double *rs = malloc(sizeof(double) * (size_t)nr * dim);  // (nr, dim) the rows in cluster order
    float *cf = malloc(sizeof(float) * (size_t)m * da);      // (m, dim + 1) [−2c, ‖c‖²]
    int *qord = malloc(sizeof(int) * (size_t)nq);            // (nq) queries by their guess's cluster
    int *qfill = calloc((size_t)m + 1, sizeof(int));         // (m + 1) counting-sort offsets
    if (!cen || !rad || !drc || !rs || !cf || !qord || !qfill) {
        free(cen), free(rad), free(drc), free(rs), free(cf), free(qord), free(qfill);
        return dfm_error_set(err, "fmap_nn_search_warm: out of memory (m=%d, dim=%d)", m, dim);
    }
    double rmax2 = 0.0, cmax2 = 0.0;
    for (int c = 0; c < m; c++) {
        double *ce = cen + (size_t)c * dim;
        const int s0 = cl->start[c], s1 = cl->start[c + 1];
        for (int t = s0; t < s1; t++) {
            const double *r = ref + (size_t)cl->order[t] * ldr;
            double *rt = rs + (size_t)t * dim;
            for (int u = 0; u < dim; u++) rt[u] = r[u], ce[u] += r[u];
            const double n2 = row_norm2(r, dim);
            rmax2 = n2 > rmax2 ? n2 : rmax2;
        }
        if (s1 > s0)
            for (int u = 0; u < dim; u++) ce[u] /= (double)(s1 - s0);
        double rc = 0.0, c2 = 0.0;
        for (int t = s0; t < s1; t++) {
            drc[t] = sqrt(row_dist2(rs + (size_t)t * dim, ce, dim));
            rc = drc[t] > rc ? drc[t] : rc;
        }
        rad[c] = rc;
        for (int u = 0; u < dim; u++) cf[(size_t)c * da + u] = (float)(-2.0 * ce[u]), c2 += ce[u] * ce[u];
        cf[(size_t)c * da + dim] = (float)c2;
        cmax2 = c2 > cmax2 ? c2 : cmax2;
    }
    const double rmax = sqrt(rmax2), cmax = sqrt(cmax2);
    // Queries whose guesses share a cluster visit nearly the same candidates: run them
    // together (cache reuse, and one score GEMM per block). No result depends on the order.
    for (int i = 0; i < nq; i++) qfill[cl->label[guess[i]] + 1]++;
    for (int c = 0; c < m; c++) qfill[c + 1] += qfill[c];
    for (int i = 0; i < nq; i++) qord[qfill[cl->label[guess[i]]]++] = i;
    const double u_f = (double)FLT_EPSILON * 0.5;
    const int nblocks = (nq + NN_WARM_BQ - 1) / NN_WARM_BQ;
    long long n_rows = 0, n_clusters = 0;
    int failed = 0;
#pragma omp parallel reduction(+ : n_rows, n_clusters)
    {
        float *qt = malloc(sizeof(float) * NN_WARM_BQ * da);  // (BQ, dim + 1) [q, 1]
        float *st = malloc(sizeof(float) * NN_WARM_BQ * m);   // (BQ, m) ‖c‖² − 2 q·c
        int *cand = malloc(sizeof(int) * (size_t)m);          // (m) candidate clusters of a query
        if (!qt || !st || !cand) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(dynamic, 1)
        for (int blk = 0; blk < nblocks; blk++) {
            if (!qt || !st || !cand) continue;
            const int b0 = blk * NN_WARM_BQ, bq = nq - b0 < NN_WARM_BQ ? nq - b0 : NN_WARM_BQ;
            for (int r = 0; r < bq; r++) {
                const double *q = query + (size_t)qord[b0 + r] * ldq;
                for (int u = 0; u < dim; u++) qt[(size_t)r * da + u] = (float)q[u];
                qt[(size_t)r * da + dim] = 1.0f;
            }
            // Float lower bounds on every centroid distance of the block: st = Q Cᵀ (bq, m).
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, bq, m, da, 1.0f, qt, da, cf, da, 0.0f, st, m);
            for (int r = 0; r < bq; r++) {
                const int i = qord[b0 + r];
                const double *q = query + (size_t)i * ldq;
                const double qn2 = row_norm2(q, dim), qn = sqrt(qn2);
                // Slack on the exact bounds: far above the rounding error of a square root of
                // a sum of dim squares of numbers below ‖q‖ + 2·max‖r‖ (relative ~dim·1e-16).
                const double tol = 1e-9 * (qn + 2.0 * rmax);
                // Rounding bound of a float score (as in fmap_nn_search): the exact ‖q − c‖²
                // is at least st + ‖q‖² − e.
                const double e = 1.5 * u_f * ((2.0 * dim + 6.0) * qn * cmax + (dim + 2.0) * cmax2);
                const float *sr = st + (size_t)r * m;
                int bj = guess[i];
                double best = row_dist2(q, ref + (size_t)bj * ldr, dim);
                double ub = sqrt(best) + tol;
                const int g = cl->label[bj];
                long long rows = 1, clus = 0;
                // The guess's own cluster first: it tightens the bound most.
                const double dqg = sqrt(row_dist2(q, cen + (size_t)g * dim, dim));
                for (int t = cl->start[g]; t < cl->start[g + 1]; t++) {
                    if (fabs(dqg - drc[t]) > ub) continue;  // ‖q − r‖ ≥ |‖q − c‖ − ‖r − c‖|
                    const int j = cl->order[t];
                    double d = row_dist2_bounded(q, rs + (size_t)t * dim, dim, best);
                    rows++;
                    if (d < best || (d == best && j < bj)) best = d, bj = j, ub = sqrt(best) + tol;
                }
                // Candidate clusters: every member is at least ‖q − c‖ − ρ_c away, so keep c
                // only if the float lower bound st + ‖q‖² − e ≤ (ub + ρ_c)². One vectorisable
                // pass with the bound of now (it only shrinks later, so this is a superset).
                // (In double: the float score's error is in e; the rest rounds ~1e-16·‖q‖²,
                // far below the slack tol puts into ub.)
                int nc = 0, c = 0;
                const double off = qn2 - e;
                const nn_v4d ubv = {ub, ub, ub, ub}, offv = {off, off, off, off};
                for (; c + 4 <= m; c += 4) {  // 4 clusters at a time; candidates are rare
                    nn_v4f s4;
                    memcpy(&s4, sr + c, sizeof s4);
                    const nn_v4d l = ubv + nn_load4(rad + c);
                    const nn_v4l keep = __builtin_convertvector(s4, nn_v4d) + offv <= l * l;
                    if (keep[0] | keep[1] | keep[2] | keep[3])
                        for (int u = 0; u < 4; u++)
                            if (keep[u]) cand[nc++] = c + u;
                }
                for (; c < m; c++)
                    if ((double)sr[c] + off <= (ub + rad[c]) * (ub + rad[c])) cand[nc++] = c;
                for (int a = 0; a < nc; a++) {
                    const int c = cand[a];
                    if (c == g) continue;
                    const double lim = (ub + rad[c]) * (ub + rad[c]);
                    const double d2 = row_dist2_bounded(q, cen + (size_t)c * dim, dim, lim);
                    clus++;
                    if (d2 > lim) continue;
                    const double dqc = sqrt(d2);
                    for (int t = cl->start[c]; t < cl->start[c + 1]; t++) {
                        if (fabs(dqc - drc[t]) > ub) continue;
                        const int j = cl->order[t];
                        double d = row_dist2_bounded(q, rs + (size_t)t * dim, dim, best);
                        rows++;
                        if (d < best || (d == best && j < bj)) best = d, bj = j, ub = sqrt(best) + tol;
                    }
                }
                nn[i] = bj;
                n_rows += rows, n_clusters += clus;
            }
        }
        free(qt), free(st), free(cand);
    }
    free(cen), free(rad), free(drc), free(rs), free(cf), free(qord), free(qfill);
    if (failed) return dfm_error_set(err, "fmap_nn_search_warm: out of memory for the score tiles");
    if (stats) stats->rows = n_rows, stats->clusters = n_clusters;
    return 0;
}
