#include "train/validation.h"

#include <stdlib.h>
#include <string.h>

#include "core/timer.h"

void validation_free(Validation *v, const OpsProvider *prov) {
    if (v->ds) {
        for (int i = 0; v->sd && i < v->ds->n; i++)
            if (v->sd[i].shape) pipeline_shape_release(&v->sd[i], prov);
        for (int i = 0; v->tab && i < v->ds->n; i++) fmap_geo_table_free(&v->tab[i]);
        for (int i = 0; v->feat && i < v->ds->n; i++) free(v->feat[i]);
        for (int i = 0; v->full && i < v->ds->n; i++) free(v->full[i]);
    }
    free(v->sd);
    free(v->tab);
    free(v->feat);
    free(v->full);
    free(v->res);
    free(v->pairs);
    free(v->shapes);
    memset(v, 0, sizeof *v);
}

int validation_init(Validation *v, Dataset *ds, const DfmConfig *cfg, const OpsProvider *prov, FILE *log,
                    DfmError *err) {
    memset(v, 0, sizeof *v);
    v->cfg = *cfg;
    if (pipeline_inference_config(&v->cfg, "(validation)", err)) return -1;
    cfg = &v->cfg;
    v->ds = ds;
    double t0 = dfm_now_ms();
    if (dataset_val_pairs(ds, cfg->eval.val_pairs, cfg->train.seed, &v->pairs, &v->n_pairs, err)) return -1;
    v->shapes = malloc(sizeof(int) * (size_t)ds->n_val);
    v->sd = calloc((size_t)ds->n, sizeof *v->sd);
    v->tab = calloc((size_t)ds->n, sizeof *v->tab);
    v->feat = calloc((size_t)ds->n, sizeof *v->feat);
    v->full = calloc((size_t)ds->n, sizeof *v->full);
    v->res = calloc((size_t)v->n_pairs, sizeof *v->res);
    char *used = calloc((size_t)ds->n, 1);
    int rc = 0;
    if (!v->shapes || !v->sd || !v->tab || !v->feat || !v->full || !v->res || !used)
        rc = dfm_error_set(err, "validation: out of memory");
    for (int q = 0; q < 2 * v->n_pairs && !rc; q++)
        if (!used[v->pairs[q]]) used[v->pairs[q]] = 1, v->shapes[v->n_shapes++] = v->pairs[q];
    if (!rc) rc = dataset_load(ds, v->shapes, v->n_shapes, true, err);
    if (!rc) rc = dataset_precompute(ds, v->shapes, v->n_shapes, cfg->model.k_eig, prov, false, log, err);
    for (int t = 0; t < v->n_shapes && !rc; t++)
        rc = pipeline_shape_prepare(&v->sd[v->shapes[t]], ds, v->shapes[t], cfg, prov, NULL, err);
    // Geodesic tables of the targets, from their ground-truth vertices.
    memset(used, 0, (size_t)ds->n);
    for (int q = 0; q < v->n_pairs && !rc; q++) {
        int t = v->pairs[2 * q + 1];
        if (used[t]) continue;
        used[t] = 1;
        const Shape *s = &ds->shapes[t];
        rc = fmap_geo_table_build(&v->tab[t], &s->mesh, s->gt, s->n_gt, err);
        v->table_mb += rc ? 0 : (double)v->tab[t].nsrc * v->tab[t].nv * sizeof(float) / 1e6;
    }
    free(used);
    if (rc) {
        validation_free(v, prov);
        return -1;
    }
    if (log)
        fprintf(log, "validation: %d pairs of %d shapes ready in %.1f s (geodesic tables %.0f MB)\n", v->n_pairs,
                v->n_shapes, (dfm_now_ms() - t0) / 1000, v->table_mb);
    return 0;
}

int validation_run(Validation *v, Graph *g, DiffusionNet *net, double *mean_x100, DfmError *err) {
    const DfmConfig *cfg = &v->cfg;
    const Dataset *ds = v->ds;
    int k = cfg->fmap.k, P = cfg->model.out_features;
    // The forward clamps the diffusion times in place (diffusion_clamp_time): keep the
    // parameters as they were, so that the training state is exactly that of a run without
    // validation (the evaluation itself sees the clamped times, as dfm eval does).
    real *saved = params_save(&net->params);
    if (!saved) return dfm_error_set(err, "validation: out of memory");
    bool training = g->training, record = g->record;
    g->training = false;
    g->record = false;
    int rc = 0;
    for (int t = 0; t < v->n_shapes && !rc; t++) {
        int i = v->shapes[t];
        graph_reset(g);
        Tensor *f = NULL;
        Tensor *a = pipeline_forward(g, net, &v->sd[i], NULL, &f);
        if (!a) {
            rc = dfm_error_set(err, "validation shape %s: %s", ds->shapes[i].name, g->err.msg);
            break;
        }
        if (!v->feat[i] && !(v->feat[i] = malloc(sizeof(real) * (size_t)k * (size_t)P))) {
            rc = dfm_error_set(err, "validation: out of memory");
            break;
        }
        memcpy(v->feat[i], a->data, sizeof(real) * (size_t)k * (size_t)P);
        if (cfg->eval.pointmap == CFG_POINTMAP_FEATURES) {
            size_t nf = (size_t)v->sd[i].shape->mesh.nv * (size_t)P;
            if (!v->full[i] && !(v->full[i] = malloc(sizeof(real) * nf))) {
                rc = dfm_error_set(err, "validation: out of memory");
                break;
            }
            memcpy(v->full[i], f->data, sizeof(real) * nf);
        }
    }
    for (int q = 0; q < v->n_pairs && !rc; q++) {
        int ix = v->pairs[2 * q], iy = v->pairs[2 * q + 1];
        const ShapeData *x = &v->sd[ix], *y = &v->sd[iy];
        const Shape *sx = x->shape, *sy = y->shape;
        int *p2p = malloc(sizeof(int) * (size_t)sx->mesh.nv);
        if (!p2p) {
            rc = dfm_error_set(err, "validation: out of memory");
            break;
        }
        FmapPairResult *r = &v->res[q];
        memset(r, 0, sizeof *r);
        snprintf(r->src, sizeof r->src, "%.63s", sx->name);
        snprintf(r->tgt, sizeof r->tgt, "%.63s", sy->name);
        int n = sx->n_gt < sy->n_gt ? sx->n_gt : sy->n_gt;
        rc = pipeline_pair_pointmap(p2p, NULL, g, x, y, v->feat[ix], v->feat[iy], v->full[ix], v->full[iy], P, cfg,
                                    0, 0, err);
        if (!rc) rc = fmap_eval_pair(NULL, &r->err_x100, p2p, sx->mesh.nv, sx->gt, sy->gt, n, &v->tab[iy], err);
        free(p2p);
    }
    graph_reset(g);
    g->training = training;
    g->record = record;
    params_restore(&net->params, saved);
    free(saved);
    if (rc) return -1;
    FmapEvalSummary sum;
    fmap_eval_summarize(&sum, v->res, v->n_pairs);
    *mean_x100 = sum.mean_x100;
    return 0;
}
