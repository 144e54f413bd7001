#include "train/loss_terms.h"

#include <stdlib.h>

#include "core/arena.h"
#include "fmap/ops/coupling.h"
#include "fmap/fmap_gt.h"
#include "fmap/ops/losses.h"
#include "fmap/ops/sinkhorn_loss.h"
#include "train/pipeline.h"

bool loss_term_active(int t, bool supervised, const double *w) {
    return t >= 0 && t < LOSS_N_TERMS && LOSS_TERMS[t].needs_gt == supervised && w[t] > 0;
}

// weight × t, the multiplication skipped for weight 1 (exact either way).
static Tensor *weighted(Graph *g, Tensor *t, double weight, double *value) {
    if (!t) return NULL;
    *value = (double)t->data[0];
    return weight == 1.0 ? t : ag_scale(g, t, weight);
}

static Tensor *build_bij(const LossTermInputs *in, double w, double *value) {
    return weighted(in->g, fmap_loss_bijectivity(in->g, in->cxy, in->cyx), w, value);
}

static Tensor *build_orth(const LossTermInputs *in, double w, double *value) {
    return weighted(in->g, fmap_loss_orthogonality(in->g, in->cxy, in->cyx), w, value);
}

// Raw eigenvalues (scale 1), as SURFMNet's code.
static Tensor *build_lap(const LossTermInputs *in, double w, double *value) {
    Tensor *t = fmap_loss_laplacian_commutativity(in->g, in->cxy, in->cyx, in->x->ops.evals, in->y->ops.evals, 1.0);
    return weighted(in->g, t, w, value);
}

// Descriptor commutativity with the multiplication operators of a subsample (loss.sub_pre,
// drawn from data_rng) of the feature columns, divided by k² as the SURFMNet port's mean
// over the entries (losses.h): the logged value is the divided one, the weight applied as
// w / k² in one multiplication.
static Tensor *build_desc(const LossTermInputs *in, double w, double *value) {
    Graph *g = in->g;
    const ShapeData *x = in->x, *y = in->y;
    if (g->err.failed) return NULL;
    if (!in->fx || !in->fy || in->fx->cols != in->fy->cols)
        return graph_fail(g, "loss desc", in->fx, in->fy, "both shapes' features with the same width are needed");
    double sub_pre = in->cfg->loss.sub_pre > 0 ? in->cfg->loss.sub_pre : 1;
    int p = in->fx->cols, k = in->cxy->rows, n = p;
    int *cols = arena_alloc(&g->arena, sizeof(int) * (size_t)p);
    if (!cols) return graph_fail(g, "loss desc", NULL, NULL, "out of memory");
    if (sub_pre < 1.0) n = fmap_sample_descriptors(cols, p, sub_pre, in->data_rng);
    else
        for (int i = 0; i < p; i++) cols[i] = i;
    Tensor *ox = fmap_multiplication_operators(g, in->fx, x->ops.evecs, x->ops.k, x->ops.mass, k, cols, n);
    Tensor *oy = fmap_multiplication_operators(g, in->fy, y->ops.evecs, y->ops.k, y->ops.mass, k, cols, n);
    Tensor *t = fmap_loss_descriptor_commutativity(g, in->cxy, in->cyx, ox, oy);
    if (!t) return NULL;
    double per = 1.0 / ((double)k * k);
    Tensor *out = weighted(g, t, w * per, value);
    *value *= per;
    return out;
}

// ‖C_xy − C_gt,xy‖² (+ ‖C_yx − C_gt,yx‖²), C_gt from the ground-truth correspondences
// (kept in in->cache when there is one).
static Tensor *build_sup(const LossTermInputs *in, double w, double *value) {
    Graph *g = in->g;
    if (g->err.failed) return NULL;
    int k = in->cfg->fmap.k;
    double *local = in->cache ? NULL : malloc(sizeof(double) * 2 * (size_t)k * (size_t)k);
    if (!in->cache && !local) return graph_fail(g, "loss sup", NULL, NULL, "out of memory");
    DfmError e = {0};
    const double *gxy = local, *gyx = local ? local + k * k : NULL;
    if (in->cache) {
        gxy = step_cache_gt_map(in->cache, in->x, in->y, &e);
        if (gxy && in->cyx) gyx = step_cache_gt_map(in->cache, in->y, in->x, &e);
    } else if (step_gt_map_compute(local, in->x, in->y, &e) ||
               (in->cyx && step_gt_map_compute(local + k * k, in->y, in->x, &e))) {
        gxy = NULL;
    }
    Tensor *t = !gxy || (in->cyx && !gyx) ? graph_fail(g, "loss sup", NULL, NULL, e.msg)
                                          : fmap_loss_supervised(g, in->cxy, gxy);
    if (t && in->cyx) t = ag_add(g, t, fmap_loss_supervised(g, in->cyx, gyx));
    free(local);
    return weighted(g, t, w, value);
}

// Coupling of both maps with the features' soft point maps (coupling.h), on a fresh vertex
// sample of each shape (drawn from data_rng, kept in the arena for backward):
//     L(C_xy; F_x → F_y) + L(C_yx; F_y → F_x).
static Tensor *build_couple(const LossTermInputs *in, double w, double *value) {
    Graph *g = in->g;
    if (g->err.failed) return NULL;
    const ShapeData *sd[2] = {in->x, in->y};
    CouplingShape cs[2];
    for (int t = 0; t < 2; t++) {
        int nv = sd[t]->ops.nv, n = in->cfg->loss.couple_samples > 0 ? in->cfg->loss.couple_samples : nv;
        int *idx = arena_alloc(&g->arena, sizeof(int) * (size_t)nv);
        if (!idx) return graph_fail(g, "loss couple", NULL, NULL, "out of memory");
        int got = fmap_coupling_sample(idx, nv, n, in->data_rng);
        cs[t] = (CouplingShape){.basis = pipeline_basis(sd[t]), .samples = idx, .n = got};
    }
    double tau = in->cfg->loss.tau;
    Tensor *l = fmap_loss_coupling(g, in->cxy, in->fx, in->fy, &cs[0], &cs[1], tau);
    if (l && in->cyx) l = ag_add(g, l, fmap_loss_coupling(g, in->cyx, in->fy, in->fx, &cs[1], &cs[0], tau));
    return weighted(g, l, w, value);
}

// The orientation operators of a shape as a constant (n·k, k) tensor.
static Tensor *orientation_tensor(Graph *g, const ShapeData *sd) {
    int k = sd->k, n = sd->n_orient;
    Tensor *t = graph_tensor(g, n * k, k, "orientation operators");
    if (t)
        for (size_t i = 0; i < (size_t)n * k * k; i++) t->data[i] = (real)sd->orient[i];
    return t;
}

// Σ_f ‖C_xy O^x_f − O^y_f C_xy‖² + ‖C_yx O^y_f − O^x_f C_yx‖², as descriptor commutativity
// with constant operators.
static Tensor *build_orient(const LossTermInputs *in, double w, double *value) {
    Graph *g = in->g;
    if (g->err.failed) return NULL;
    const ShapeData *x = in->x, *y = in->y;
    if (!x->orient || !y->orient || x->n_orient != y->n_orient)
        return graph_fail(g, "loss orient", NULL, NULL,
                          "loss.w_orient > 0 but the orientation operators were not prepared");
    Tensor *ox = orientation_tensor(g, x), *oy = orientation_tensor(g, y);
    Tensor *t = ox && oy ? fmap_loss_descriptor_commutativity(g, in->cxy, in->cyx, ox, oy) : NULL;
    return weighted(g, t, w, value);
}

// The Sinkhorn alignment loss of both maps (sinkhorn_loss.h) on a fresh vertex sample of each
// shape (drawn from data_rng uniformly over the vertices or by area, loss.sinkhorn_sampling;
// kept in the arena for backward): L(C_xy; x, y) + L(C_yx; y, x).
static Tensor *build_sinkhorn(const LossTermInputs *in, double w, double *value) {
    Graph *g = in->g;
    if (g->err.failed) return NULL;
    const ShapeData *sd[2] = {in->x, in->y};
    SinkhornShape ss[2];
    for (int t = 0; t < 2; t++) {
        int nv = sd[t]->ops.nv, n = in->cfg->loss.sinkhorn_samples > 0 ? in->cfg->loss.sinkhorn_samples : nv;
        int *idx = arena_alloc(&g->arena, sizeof(int) * (size_t)(n > nv ? n : nv));  // area sampling may exceed nv
        if (!idx) return graph_fail(g, "loss sinkhorn", NULL, NULL, "out of memory");
        FmapBasis b = pipeline_basis(sd[t]);
        int got;
        if (in->cfg->loss.sinkhorn_sampling == CFG_SAMPLING_AREA) {
            double *cdf = arena_alloc(&g->arena, sizeof(double) * (size_t)nv);
            if (!cdf) return graph_fail(g, "loss sinkhorn", NULL, NULL, "out of memory");
            got = fmap_sample_by_mass(idx, cdf, b.mass, nv, n, in->data_rng);
            if (got < 0)
                return graph_fail(g, "loss sinkhorn", NULL, NULL,
                                  "loss.sinkhorn_sampling = area needs positive finite vertex areas");
        } else {
            got = fmap_coupling_sample(idx, nv, n, in->data_rng);
        }
        ss[t] = (SinkhornShape){.basis = b, .samples = idx, .n = got};
    }
    double eps = in->cfg->loss.sinkhorn_eps;
    int it = in->cfg->loss.sinkhorn_iters;
    Tensor *l = fmap_loss_sinkhorn(g, in->cxy, &ss[0], &ss[1], eps, it);
    if (l && in->cyx) l = ag_add(g, l, fmap_loss_sinkhorn(g, in->cyx, &ss[1], &ss[0], eps, it));
    return weighted(g, l, w, value);
}

// Default weights: SURFMNet's PyTorch port for its four terms (losses.h), the other
// unsupervised terms off, the supervised term at 1.
const LossTerm LOSS_TERMS[LOSS_N_TERMS] = {
    [LOSS_BIJ] = {"bij", "w_bij", 1e3, false, build_bij},
    [LOSS_ORTH] = {"orth", "w_orth", 1e3, false, build_orth},
    [LOSS_LAP] = {"lap", "w_lap", 1, false, build_lap},
    [LOSS_DESC] = {"desc", "w_pre", 1e5, false, build_desc},
    [LOSS_SUP] = {"sup", "w_sup", 1, true, build_sup},
    [LOSS_COUPLE] = {"couple", "w_couple", 0, false, build_couple},
    [LOSS_ORIENT] = {"orient", "w_orient", 0, false, build_orient},
    [LOSS_SINKHORN] = {"sinkhorn", "w_sinkhorn", 0, false, build_sinkhorn},
};
