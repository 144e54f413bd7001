#include "train/match.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/timer.h"
#include "fmap/pointmap.h"
#include "geom/op_cache.h"

MatchArgs match_args_defaults(void) {
    return (MatchArgs){.pointmap = -1, .fmap_mu = -1, .fmap_symmetric = -1, .k = -1, .k0 = -1, .k1 = -1, .step = 5,
                       .w_orient = fmap_axiomatic_defaults().w_orient, .mwp_params = fmap_mwp_defaults()};
}

void matched_free(Matched *m) {
    free(m->map);
    free(m->c);
    for (int i = 0; i < 2; i++) {
        fmap_axiomatic_shape_free(&m->ax[i]);
        if (m->sd[i].shape) pipeline_shape_release(&m->sd[i], &m->prov);
        free(m->feat[i]);
        free(m->full[i]);
    }
    if (m->ds_open) dataset_free(&m->ds, &m->prov);
    pipeline_model_free(&m->model);
    memset(m, 0, sizeof *m);
}

static void verbose_times(const MatchArgs *a, const AxiomaticShape *src, const AxiomaticShape *tgt, int shared,
                          const AxiomaticTimes *tm, double mwp_ms, int mwp_iters, double t0) {
    static const char *ops[] = {"built", "loaded from cache", "built, cached", "rebuilt, cached", "built, NOT cached"};
    const int cs = src->cache_status, ct = tgt->cache_status;
    if (a->verbose)
        fprintf(stderr,
                "dfm match: %s (%d vertices) -> %s (%d vertices): precompute %.0f + %.0f ms (operators %s; %s), "
                "fit %.1f ms, point map %.1f ms, zoomout %.1f ms, mwp %.1f ms (%d iterations), total %.0f ms\n",
                a->src, src->ops.nv, a->tgt, tgt->ops.nv, src->ms_total, a->one_file ? 0 : tgt->ms_total,
                ops[cs >= 0 && cs <= 4 ? cs : 0], shared ? "target = source, prepared once" : ops[ct >= 0 && ct <= 4 ? ct : 0],
                tm->fit_ms, tm->p2p_ms, tm->zoomout_ms, mwp_ms, mwp_iters, dfm_now_ms() - t0);
}

// Returns 0, or 1 (failure) / 2 (usage) with err set.
static int run_axiomatic(Matched *m, const MatchArgs *a, DfmError *err) {
    AxiomaticParams fp = fmap_axiomatic_defaults();
    if (a->k0 > 0) fp.k = a->k0;
    else if (a->k > 0) fp.k = a->k;
    fp.w_orient = a->w_orient;
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    sp.k_eig = a->k1 > fp.k ? a->k1 : fp.k;
    if (a->mwp && a->mwp_params.k > sp.k_eig) sp.k_eig = a->mwp_params.k;
    sp.wks_k = fp.k;
    OpCacheConfig cache;
    op_cache_default_config(&cache);
    cache.dir = a->cache_dir;
    cache.enabled = !a->no_cache;
    sp.cache = &cache;
    ZoomOutParams zo = {.k_init = fp.k, .k_final = a->k1, .step = a->step, .n_samples = a->n_samples};
    double t0 = dfm_now_ms();
    // Two files with the same mesh: the target is a copy of the prepared source.
    int shared = a->one_file;
    if (a->src_mesh) {
        if (fmap_axiomatic_shape_from_mesh(&m->ax[0], a->src_mesh, &sp, err) ||
            (!a->one_file && fmap_axiomatic_shape_from_mesh(&m->ax[1], a->tgt_mesh, &sp, err)))
            return 1;
    } else if (a->one_file ? fmap_axiomatic_shape_load(&m->ax[0], a->src, &sp, err)
                           : fmap_axiomatic_shape_load_pair(&m->ax[0], &m->ax[1], a->src, a->tgt, &sp, &shared, err)) {
        return 1;
    }
    const AxiomaticShape *src = &m->ax[0], *tgt = a->one_file ? &m->ax[0] : &m->ax[1];
    if (a->n_samples >= src->ops.nv)
        fprintf(stderr, "dfm match: note: --samples %d is not fewer than the %d vertices of %s: ZoomOut runs on all "
                        "vertices (as --samples 0)\n", a->n_samples, src->ops.nv, a->src);
    m->src = &src->mesh;
    m->tgt = &tgt->mesh;
    m->kc = a->k1 > 0 ? a->k1 : a->mwp ? a->mwp_params.k : fp.k;
    m->k_eig = sp.k_eig;
    m->map = malloc(sizeof(int) * (size_t)src->ops.nv);
    m->c = malloc(sizeof(double) * (size_t)m->kc * (size_t)m->kc);
    if (!m->map || !m->c) return dfm_error_set(err, "out of memory"), 1;
    AxiomaticTimes tm;
    if (fmap_axiomatic_match(m->map, NULL, src, tgt, &fp, a->k1 > 0 ? &zo : NULL, &tm, err)) return 1;
    double mwp_ms = 0;
    int mwp_iters = 0;
    if (a->mwp) {  // x = tgt, y = src, as fmap_axiomatic_match
        FmapBasis bx = fmap_axiomatic_basis(tgt), by = fmap_axiomatic_basis(src);
        MwpParams mp = a->mwp_params;
        if (tgt->clusters.n == tgt->ops.nv) mp.clusters_x = &tgt->clusters;
        double t1 = dfm_now_ms();
        if (fmap_mwp_refine(NULL, m->map, m->map, &bx, &by, &mp, &mwp_iters, err)) return 1;
        mwp_ms = dfm_now_ms() - t1;
    }
    if (a->want_fmap) {
        // The functional map of the final point map, C = Φ_src⁺ Φ_tgt[map] (M-orthogonal
        // projection), rather than the fitted energy minimiser: that one is not norm-preserving
        // (C[0][0] = 0.27 on tr_reg_091 -> 080), so it would shrink every function carried through it.
        FmapBasis bt = fmap_axiomatic_basis(tgt), bs = fmap_axiomatic_basis(src);
        if (fmap_C_from_pointmap(m->c, m->map, m->kc, m->kc, &bt, &bs, err)) return 1;
    }
    verbose_times(a, src, tgt, shared, &tm, mwp_ms, mwp_iters, t0);
    return 0;
}

static int run_model(Matched *m, const MatchArgs *a, DfmError *err) {
    double t0 = dfm_now_ms();
    PipelineModel *pm = a->open_model;
    if (!pm) {
        if (pipeline_model_open(&m->model, a->model, err)) return 1;
        pm = &m->model;
    }
    if (a->pointmap >= 0) pm->cfg.eval.pointmap = a->pointmap;
    if (a->fmap_k > 0 && pipeline_model_set_fmap_k(pm, a->fmap_k, err)) return 2;
    if (pipeline_model_set_fmap_solve(pm, a->fmap_mu, a->fmap_symmetric, err)) return 2;
    const DfmConfig *cfg = &pm->cfg;
    const bool from_features = cfg->eval.pointmap == CFG_POINTMAP_FEATURES;
    int k0 = cfg->eval.zoomout_k0, k1 = cfg->eval.zoomout_k1;
    if (a->zoom_none) k0 = k1 = 0;
    else if (a->k1 > 0) k0 = a->k0, k1 = a->k1;
    if (pipeline_zoomout_check(cfg, k0, k1, err)) return 2;
    if (adapt_configure(&pm->cfg, &a->adapt, err)) return 2;  // --adapt-set: loss keys only
    const char *paths[2] = {a->src, a->tgt};
    int n = a->one_file ? 1 : 2;
    if (a->src_mesh) {
        const Mesh *meshes[2] = {a->src_mesh, a->tgt_mesh};
        if (dataset_from_meshes(&m->ds, meshes, paths, n, err)) return 1;
        m->ds_open = true;
    } else {
        if (dataset_from_files(&m->ds, paths, n, err)) return 1;
        m->ds_open = true;
        int which[2] = {0, 1};
        if (dataset_load(&m->ds, which, n, false, err)) return 1;
    }
    ops_provider_init(&m->prov, &m->pctx, a->cache_dir ? a->cache_dir : cfg->data.cache_dir);
    if (a->no_cache) m->pctx.use_cache = 0;
    double t1 = dfm_now_ms();
    for (int i = 0; i < n; i++)
        if (pipeline_shape_prepare(&m->sd[i], &m->ds, i, cfg, &m->prov, NULL, err)) return 1;
    double t2 = dfm_now_ms();
    const ShapeData *x = &m->sd[0], *y = &m->sd[n - 1];
    if (a->adapt.steps > 0) {
        if (adapt_pair_features(&m->feat[0], &m->feat[1], from_features ? &m->full[0] : NULL,
                                from_features ? &m->full[1] : NULL, NULL, NULL, pm, x, y, &a->adapt, err))
            return 1;
        n = 2;  // the adapted features of src and tgt (of one mesh twice: the two sides of the pair)
    } else {
        for (int i = 0; i < n; i++)
            if (pipeline_model_features(&m->feat[i], from_features ? &m->full[i] : NULL, pm, &m->sd[i], err))
                return 1;
    }
    double t3 = dfm_now_ms();
    m->src = &x->shape->mesh;
    m->tgt = &y->shape->mesh;
    m->kc = k1 > 0 ? k1 : cfg->fmap.k;
    m->k_eig = cfg->model.k_eig;
    m->map = malloc(sizeof(int) * (size_t)m->src->nv);
    m->c = malloc(sizeof(double) * (size_t)m->kc * (size_t)m->kc);
    if (!m->map || !m->c) return dfm_error_set(err, "out of memory"), 1;
    if (pipeline_pair_pointmap(m->map, m->c, &pm->g, x, y, m->feat[0], m->feat[n - 1], m->full[0], m->full[n - 1],
                               cfg->model.out_features,
                               cfg, k0, k1, err))
        return 1;
    if (a->verbose)
        fprintf(stderr,
                "dfm match: %s (%d vertices) -> %s (%d vertices) with %s: read + model %.0f ms, operators %.0f ms, "
                "features %.0f ms, map %.0f ms%s, total %.0f ms\n",
                a->src, m->src->nv, a->tgt, m->tgt->nv, a->model ? a->model : "the model", t1 - t0, t2 - t1, t3 - t2, dfm_now_ms() - t3,
                k1 > 0 ? " (with ZoomOut)" : "", dfm_now_ms() - t0);
    return 0;
}


int match_run(Matched *m, const MatchArgs *a, DfmError *err) {
    if (a->src_mesh && !a->tgt_mesh) return dfm_error_set(err, "match_run: a source mesh without a target mesh"), 2;
    return a->model || a->open_model ? run_model(m, a, err) : run_axiomatic(m, a, err);
}
