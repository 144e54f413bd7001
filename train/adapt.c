#include "train/adapt.h"

#include <stdlib.h>
#include <string.h>

#include "core/hash.h"

int adapt_check(const DfmConfig *cfg, const AdaptParams *p, DfmError *err) {
    if (p->steps <= 0) return 0;
    if (cfg->loss.type != CFG_LOSS_UNSUPERVISED)
        return dfm_error_set(err, "test-time adaptation fine-tunes with the model's unsupervised loss, and this model "
                                  "was trained with loss.type: supervised (it would need the test pair's ground "
                                  "truth); use an unsupervised checkpoint or drop --adapt");
    return 0;
}

int adapt_configure(DfmConfig *cfg, const AdaptParams *p, DfmError *err) {
    if (p->n_loss_set > 0 && p->steps <= 0)
        return dfm_error_set(err, "--adapt-set %s changes the adaptation's loss, but there is no adaptation: add --adapt N",
                             p->loss_set[0]);
    for (int i = 0; i < p->n_loss_set; i++) {
        if (strncmp(p->loss_set[i], "loss.", 5) != 0)
            return dfm_error_set(err, "--adapt-set %s: only loss.* keys can be changed for the adaptation "
                                      "(e.g. loss.sinkhorn_sampling=area)", p->loss_set[i]);
        DfmError e = {0};
        if (config_set(cfg, p->loss_set[i], &e)) return dfm_error_set(err, "--adapt-set: %s", e.msg);
    }
    if (p->n_loss_set > 0) {
        DfmError e = {0};
        if (config_validate(cfg, "--adapt-set", &e)) return dfm_error_set(err, "%s", e.msg);
    }
    return adapt_check(cfg, p, err);
}

int adapt_set_option(const CliOption *o, const char *value, DfmError *err) {
    AdaptParams *p = o->target;
    if (p->n_loss_set >= ADAPT_MAX_SET) {
        dfm_error_set(err, "is given more than %d times", ADAPT_MAX_SET);
        return -1;
    }
    if (!value || !strchr(value, '=')) return -1;
    p->loss_set[p->n_loss_set++] = value;
    return 0;
}

static uint64_t pair_seed(const DfmConfig *cfg, const ShapeData *x, const ShapeData *y) {
    uint64_t h = dfm_hash64(x->shape->name, strlen(x->shape->name), (uint64_t)cfg->train.seed);
    return dfm_hash_combine(h, dfm_hash64(y->shape->name, strlen(y->shape->name), 0x5AD0A7ULL));
}

int adapt_pair_features(real **A_out, real **B_out, real **Fx_out, real **Fy_out, double *loss_first,
                        double *loss_last, PipelineModel *m, const ShapeData *x, const ShapeData *y, const AdaptParams *p, DfmError *err) {
    *A_out = *B_out = NULL;
    if (Fx_out) *Fx_out = NULL;
    if (Fy_out) *Fy_out = NULL;
    const DfmConfig *cfg = &m->cfg;
    if (adapt_check(cfg, p, err)) return -1;
    ParamSet *ps = &m->net.params;
    real *saved = params_save(ps);  // the checkpoint's weights, restored at the end
    if (!saved) return dfm_error_set(err, "pair %s -> %s: out of memory", x->shape->name, y->shape->name);
    // The orientation term needs each shape's operators (fixed, from the shape alone).
    ShapeData xa = *x, ya = *y;
    double *ox = NULL, *oy = NULL;
    int rc = 0;
    if (loss_term_active(LOSS_ORIENT, false, cfg->loss.weight)) {  // (adapt_check: unsupervised)
        rc = pipeline_orientation_operators(&ox, &xa, cfg->loss.orient_wks, err);
        if (!rc) rc = pipeline_orientation_operators(&oy, &ya, cfg->loss.orient_wks, err);
        xa.orient = ox, ya.orient = oy;
        xa.n_orient = ya.n_orient = PIPELINE_N_ORIENT;
    }
    uint64_t seed = pair_seed(cfg, x, y);
    Graph g;
    graph_init(&g, 0, seed * 0x632BE59BD9B4E019ULL + 7);
    g.training = false;  // no dropout: 3 test pairs, 10 steps: 2.850 without, 2.944 with (2.791 not adapted)
    Rng data_rng;
    rng_seed(&data_rng, seed * 0xD6E8FEB86659FD93ULL + 3);
    AdamConfig ac = pipeline_adam_config(cfg, p->steps);
    ac.schedule = LR_CONSTANT;
    if (p->lr > 0) ac.lr = p->lr;
    Adam opt;
    bool opt_ok = !rc && adam_init(&opt, ps, ac) == 0;
    if (!rc && !opt_ok) rc = dfm_error_set(err, "pair %s -> %s: out of memory", x->shape->name, y->shape->name);
    for (int s = 0; s < p->steps && !rc; s++) {
        PipelineStep res;
        rc = pipeline_train_step(&g, &m->net, &opt, cfg, &xa, &ya, NULL, &data_rng, &res, err);
        if (!rc && s == 0 && loss_first) *loss_first = res.total;
        if (!rc && loss_last) *loss_last = res.total;
    }
    if (!rc) rc = pipeline_model_features(A_out, Fx_out, m, x, err);
    if (!rc) rc = pipeline_model_features(B_out, Fy_out, m, y, err);
    if (opt_ok) adam_free(&opt);
    graph_free(&g);
    free(ox);
    free(oy);
    params_restore(ps, saved);
    params_zero_grad(ps);
    free(saved);
    if (rc) {
        free(*A_out);
        free(*B_out);
        *A_out = *B_out = NULL;
        if (Fx_out) free(*Fx_out), *Fx_out = NULL;
        if (Fy_out) free(*Fy_out), *Fy_out = NULL;
    }
    return rc;
}
