#include "train/ops_provider.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geom/op_cache.h"
#include "geom/shape_prepare.h"

static void cache_config(const OpsProviderCtx *ctx, OpCacheConfig *cc) {
    op_cache_default_config(cc);
    cc->dir = ctx->cache_dir[0] ? ctx->cache_dir : NULL;
    cc->enabled = ctx->use_cache;
    cc->normalized = 1;  // dataset.c normalises every mesh (geom_shape_read) before this
}

static int provider_get(void *vctx, const Shape *s, int k, Operators *out, DfmError *err) {
    const OpsProviderCtx *ctx = vctx;
    OpCacheConfig cc;
    cache_config(ctx, &cc);
    DfmError local = {0};
    ShapeOpsOptions so = {.k = k, .cache = &cc, .parts = OPERATORS_ALL};
    if (geom_shape_operators(out, NULL, &s->mesh, &so, &local))
        return dfm_error_set(err, "shape '%s' (%s): operators: %s", s->name, s->path, local.msg);
    return 0;
}

static void provider_release(void *ctx, Operators *ops) {
    (void)ctx;
    geom_operators_free(ops);
}

void ops_provider_init(OpsProvider *prov, OpsProviderCtx *ctx, const char *cache_dir) {
    snprintf(ctx->cache_dir, sizeof ctx->cache_dir, "%s", cache_dir ? cache_dir : "");
    ctx->use_cache = 1;
    prov->get = provider_get;
    prov->release = provider_release;
    prov->ctx = ctx;
}
