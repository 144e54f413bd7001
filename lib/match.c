// libdfm: matching two meshes (include/dfm/match.h) through train/match.h, the engine of
// dfm match, with the meshes in memory instead of files.
#include "dfm/match.h"

#include <string.h>

#include "fmap/zoomout_range.h"
#include "lib/handles.h"
#include "train/match.h"

static bool same_mesh(const Mesh *a, const Mesh *b) {
    return a == b || (a->nv == b->nv && a->nf == b->nf &&
                      !memcmp(a->verts, b->verts, sizeof(double) * 3 * (size_t)a->nv) &&
                      !memcmp(a->faces, b->faces, sizeof(int) * 3 * (size_t)a->nf));
}

DFM_API int dfm_match(int *map, const DfmMesh *src, const DfmMesh *tgt, DfmModel *model, int zoomout_k0,
                      int zoomout_k1, int flags, DfmError *err) {
    if (!map || !src || !tgt) return dfm_error_set(err, "dfm_match: map, src and tgt must not be NULL");
    MatchArgs a = match_args_defaults();
    if (zoomout_k0 == 0 && zoomout_k1 == 0) {
        a.zoom_none = true;
    } else if (zoomout_k0 >= FMAP_ZOOMOUT_K_MIN && zoomout_k1 >= zoomout_k0 && zoomout_k1 <= FMAP_ZOOMOUT_K_MAX) {
        // The rule of dfm match --zoomout (fmap/zoomout_range.h); what the model and the
        // meshes allow on top is checked by match_run, as for dfm match.
        a.k0 = zoomout_k0;
        a.k1 = zoomout_k1;
    } else if (zoomout_k0 != -1 || zoomout_k1 != -1) {
        return dfm_error_set(err, "dfm_match: zoomout %d:%d: use -1, -1 (default), 0, 0 (none) or %s", zoomout_k0,
                             zoomout_k1, FMAP_ZOOMOUT_RANGE_RULE);
    }
    a.src = "source";
    a.tgt = "target";
    a.src_mesh = &src->m;
    a.tgt_mesh = &tgt->m;
    a.one_file = same_mesh(&src->m, &tgt->m);
    a.open_model = model ? &model->pm : NULL;
    a.no_cache = (flags & DFM_NO_CACHE) != 0;
    Matched m;
    memset(&m, 0, sizeof m);
    int rc = match_run(&m, &a, err);
    if (!rc) memcpy(map, m.map, sizeof(int) * (size_t)src->m.nv);
    matched_free(&m);
    return rc ? -1 : 0;
}
