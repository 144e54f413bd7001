// libdfm: a trained model and its per-vertex features (include/dfm/model.h) over
// train/pipeline.h: the shape prepared as dfm eval and dfm match prepare it (operators from
// the op cache, input features), then the network's forward.
#include "dfm/model.h"

#include <stdlib.h>
#include <string.h>

#include "lib/handles.h"
#include "train/dataset.h"
#include "train/ops_provider.h"

DFM_API DfmModel *dfm_model_open(const char *path, DfmError *err) {
    if (!path) return dfm_error_set(err, "dfm_model_open: path is NULL"), NULL;
    DfmModel *h = calloc(1, sizeof *h);
    if (!h) return dfm_error_set(err, "%s: out of memory", path), NULL;
    if (pipeline_model_open(&h->pm, path, err)) {
        dfm_model_free(h);
        return NULL;
    }
    return h;
}

DFM_API void dfm_model_free(DfmModel *model) {
    if (!model) return;
    pipeline_model_free(&model->pm);
    free(model);
}

DFM_API int dfm_model_num_features(const DfmModel *model) { return model ? model->pm.cfg.model.out_features : 0; }
DFM_API int dfm_model_num_eigenpairs(const DfmModel *model) { return model ? model->pm.cfg.model.k_eig : 0; }

DFM_API int dfm_model_features(float *features, DfmModel *model, const DfmMesh *mesh, int flags, DfmError *err) {
    if (!features || !model || !mesh) return dfm_error_set(err, "dfm_model_features: a NULL argument");
    const DfmConfig *cfg = &model->pm.cfg;
    const Mesh *meshes[1] = {&mesh->m};
    const char *names[1] = {"mesh"};
    Dataset ds;
    if (dataset_from_meshes(&ds, meshes, names, 1, err)) return -1;
    OpsProviderCtx pctx;
    OpsProvider prov;
    ops_provider_init(&prov, &pctx, cfg->data.cache_dir);
    if (flags & DFM_NO_CACHE) pctx.use_cache = 0;
    ShapeData sd;
    memset(&sd, 0, sizeof sd);
    int rc = pipeline_shape_prepare(&sd, &ds, 0, cfg, &prov, NULL, err);
    if (!rc) {
        Graph *g = &model->pm.g;
        graph_reset(g);
        Tensor *f = NULL;
        if (!pipeline_forward(g, &model->pm.net, &sd, NULL, &f) || !f) {
            rc = dfm_error_set(err, "dfm_model_features: %s", g->err.msg);
        } else if (f->rows != mesh->m.nv || f->cols != cfg->model.out_features) {
            rc = dfm_error_set(err, "dfm_model_features: the network gave (%d, %d) features for (%d, %d)", f->rows,
                               f->cols, mesh->m.nv, cfg->model.out_features);
        } else {
            for (size_t i = 0; i < tensor_numel(f); i++) features[i] = (float)f->data[i];
        }
        graph_reset(g);
    }
    if (sd.shape) pipeline_shape_release(&sd, &prov);
    dataset_free(&ds, &prov);
    return rc ? -1 : 0;
}
