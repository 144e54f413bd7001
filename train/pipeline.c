#include "train/pipeline.h"

#include <cblas.h>  // OpenBLAS's, which declares openblas_set_num_threads
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/timer.h"
#include "fmap/axiomatic.h"
#include "fmap/nn_search.h"
#include "geom/descriptors.h"
#include "nn/input_features.h"
#include "train/checkpoint.h"

DiffusionNetConfig pipeline_net_config(const DfmConfig *cfg) {
    DiffusionNetConfig n = diffusion_net_default_config();
    n.c_out = cfg->model.out_features;
    n.width = cfg->model.width;
    n.n_blocks = cfg->model.n_blocks;
    n.n_mlp_hidden = 2;  // the reference's [hidden, hidden]
    n.mlp_hidden[0] = n.mlp_hidden[1] = cfg->model.mlp_hidden;
    n.dropout = cfg->model.dropout;
    n.k_eig = cfg->model.k_eig;
    return n;
}

int pipeline_input_channels(const DfmConfig *cfg) {
    return cfg->model.input == CFG_INPUT_XYZ ? 3 : cfg->model.n_descr;
}

FmapLayerOptions pipeline_fmap_options(const DfmConfig *cfg) {
    FmapLayerOptions o = fmap_layer_default_options();
    o.k = cfg->fmap.k;
    o.mu = cfg->fmap.mu;
    o.mask = cfg->fmap.mask == CFG_MASK_RESOLVENT ? FMAP_MASK_RESOLVENT : FMAP_MASK_LAPLACIAN;
    return o;
}

Tensor *pipeline_fmap_layer(Graph *g, const DfmConfig *cfg, Tensor *a, Tensor *b, const double *evals_x,
                            const double *evals_y) {
    return pipeline_fmap_layer_mu(g, cfg, cfg->fmap.mu, a, b, evals_x, evals_y);
}

Tensor *pipeline_fmap_layer_mu(Graph *g, const DfmConfig *cfg, double mu, Tensor *a, Tensor *b, const double *evals_x,
                               const double *evals_y) {
    FmapLayerOptions fo = pipeline_fmap_options(cfg);
    fo.mu = mu;
    if (cfg->fmap.layer != CFG_LAYER_WTFM) return fmap_layer(g, a, b, evals_x, evals_y, fo);
    WtfmLayerOptions wo = {.fm = fo, .n_scales = cfg->fmap.wtfm_scales,
                           .solve = cfg->fmap.wtfm_solve == CFG_WTFM_SOLVE_LSTSQ ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER};
    return wtfm_layer(g, a, b, evals_x, evals_y, wo);
}

void pipeline_shape_release(ShapeData *sd, const OpsProvider *prov) {
    shape_ctx_free(&sd->ctx);
    if (sd->ops_owned) prov->release(prov->ctx, &sd->ops);
    if (sd->input_owned) free(sd->input);
    free(sd->evecs_mass_k);
    memset(sd, 0, sizeof *sd);
}

int pipeline_shape_prepare(ShapeData *sd, const Dataset *ds, int i, const DfmConfig *cfg, const OpsProvider *prov,
                           StepCache *cache, DfmError *err) {
    memset(sd, 0, sizeof *sd);
    sd->index = i;
    sd->shape = &ds->shapes[i];
    const Mesh *m = &sd->shape->mesh;
    int K = cfg->model.k_eig, k = cfg->fmap.k;
    if (K > m->nv - 1)
        return dfm_error_set(err, "shape '%s' has %d vertices, too few for model.k_eig = %d eigenpairs", sd->shape->name,
                             m->nv, K);
    if (cache && i >= cache->n)
        return dfm_error_set(err, "shape %d: outside the step cache of %d shapes (internal)", i, cache->n);
    if (dataset_shape_ops(ds, i, K, prov, &sd->ops, &sd->ops_owned, err)) return -1;
    int rc = shape_ctx_from_operators(&sd->ctx, &sd->ops, K, err);
    int V = m->nv;
    sd->c_in = pipeline_input_channels(cfg);
    sd->k = k;
    bool cached = cache && cache->input[i];
    sd->input = cached ? cache->input[i] : malloc((size_t)V * (size_t)sd->c_in * sizeof *sd->input);
    sd->input_owned = !cached;
    sd->evecs_mass_k = malloc((size_t)V * (size_t)k * sizeof *sd->evecs_mass_k);
    if (!rc && (!sd->input || !sd->evecs_mass_k)) rc = dfm_error_set(err, "shape '%s': out of memory", sd->shape->name);
    if (!rc) {
        for (int v = 0; v < V; v++)
            for (int c = 0; c < k; c++)
                sd->evecs_mass_k[(size_t)v * k + c] = (real)(sd->ops.mass[v] * sd->ops.evecs[(size_t)v * sd->ops.k + c]);
        // The network's input (nn/input_features.h; a training step rotates xyz itself).
        if (cached) {
            // computed by an earlier call
        } else if (cfg->model.input == CFG_INPUT_XYZ) {
            input_features_xyz(sd->input, m->verts, V, XYZ_ROTATE_NONE, NULL, NULL);
        } else if (cfg->model.input == CFG_INPUT_HKS) {
            rc = input_features_hks(sd->input, sd->ops.evals, sd->ops.evecs, V, sd->ops.k, cfg->model.n_descr, err);
        } else {
            rc = input_features_wks(sd->input, sd->ops.evals, sd->ops.evecs, V, sd->ops.k, cfg->model.n_descr, err);
        }
    }
    if (!rc && cache && !cached) {
        cache->input[i] = sd->input;  // the cache owns it from now on
        sd->input_owned = false;
    }
    // ctx has the real-typed gradients now; nothing after this reads L, the frames or the
    // double gradients (a borrowed Shape.ops stays as the dataset holds it).
    if (!rc && sd->ops_owned) geom_operators_keep_spectrum(&sd->ops);
    if (rc) pipeline_shape_release(sd, prov);
    return rc;
}

int pipeline_orientation_operators(double **ops_out, const ShapeData *sd, int orient_wks, DfmError *err) {
    *ops_out = NULL;
    int V = sd->ops.nv, k = sd->k, K = sd->ops.k, p = PIPELINE_N_ORIENT;
    double *descr = malloc(sizeof(double) * (size_t)V * p);
    double *ops = malloc(sizeof(double) * (size_t)p * k * k);
    // geom_wks reads evecs as (V, k) rows; sd->ops.evecs has rows of K ≥ k entries. first_k
    // copies the first k columns; strided hands the rows over as they are (the old reading).
    const bool copy_k = orient_wks == CFG_ORIENT_WKS_FIRST_K && K > k;
    double *evecs_k = copy_k ? malloc(sizeof(double) * (size_t)V * k) : NULL;  // (V, k)
    int rc = (!descr || !ops || (copy_k && !evecs_k)) ? dfm_error_set(err, "shape '%s': out of memory", sd->shape->name)
                                                      : 0;
    if (!rc && evecs_k)
        for (int v = 0; v < V; v++) memcpy(evecs_k + (size_t)v * k, sd->ops.evecs + (size_t)v * K, sizeof(double) * k);
    if (!rc && geom_wks_subsampled(descr, sd->ops.evals, evecs_k ? evecs_k : sd->ops.evecs, V, k,
                                   GEOM_WKS_PYFM_ENERGIES, GEOM_WKS_PYFM_STEP, err) != p)
        rc = -1;
    free(evecs_k);
    if (!rc) {
        for (int c = 0; c < p; c++) {
            double ss = 0;
            for (int v = 0; v < V; v++) {
                double f = descr[(size_t)v * p + c];
                ss += sd->ops.mass[v] * f * f;
            }
            double inv = ss > 0 ? 1 / sqrt(ss) : 0;
            for (int v = 0; v < V; v++) descr[(size_t)v * p + c] *= inv;
        }
        FmapBasis b = pipeline_basis(sd);
        rc = fmap_orientation_operators(ops, &b, &sd->shape->mesh, descr, p, k, err);
    }
    if (!rc)
        for (int f = 0; f < p; f++) {
            // Exactly antisymmetric, as the operator is in the continuum; then unit Frobenius
            // norm, so a mirrored map costs about 4 per operator and direction whatever the
            // descriptors' gradient magnitudes (unnormalised, the term dwarfs the others and
            // drives C to 0).
            double *o = ops + (size_t)f * k * k, ss = 0;
            for (int i = 0; i < k; i++)
                for (int j = i; j < k; j++) {
                    double a = 0.5 * (o[i * k + j] - o[j * k + i]);
                    o[i * k + j] = a, o[j * k + i] = -a;
                    ss += 2 * a * a;
                }
            double inv = ss > 0 ? 1 / sqrt(ss) : 0;
            for (int i = 0; i < k * k; i++) o[i] *= inv;
        }
    free(descr);
    if (rc) {
        free(ops);
        return rc;
    }
    *ops_out = ops;
    return 0;
}

FmapBasis pipeline_basis(const ShapeData *sd) {
    FmapBasis b = {.nv = sd->ops.nv, .ld = sd->ops.k, .evecs = sd->ops.evecs, .mass = sd->ops.mass,
                   .evals = sd->ops.evals};
    return b;
}

Tensor *pipeline_forward(Graph *g, DiffusionNet *net, const ShapeData *sd, const double *R, Tensor **feat_out) {
    int V = sd->ops.nv;
    Tensor *x;
    if (R && sd->c_in == 3) {
        x = graph_tensor(g, V, 3, "input");
        if (!x) return NULL;
        for (int v = 0; v < V; v++) {
            const real *p = sd->input + 3 * (size_t)v;
            for (int r = 0; r < 3; r++)
                x->data[3 * (size_t)v + r] = (real)(R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2]);
        }
    } else {
        x = graph_const(g, V, sd->c_in, sd->input);
    }
    Tensor *f = diffusion_net_forward(g, net, &sd->ctx, x);
    if (feat_out) *feat_out = f;
    if (!f) return NULL;
    Tensor *em = graph_const(g, V, sd->k, sd->evecs_mass_k);
    return ag_matmul(g, em, f, 1, 0);  // (k, P) = (diag(M) Φ_k)ᵀ F
}

// A random rotation R (3, 3) row-major: uniform in SO(3) (CFG_AXIS_ANY), or about one
// coordinate axis by a uniform angle.
static void random_rotation(double *R, int axis, Rng *rng) {
    if (axis == CFG_AXIS_ANY) {
        random_rotation_so3(R, rng);
        return;
    }
    int a = axis - CFG_AXIS_X, b = (a + 1) % 3, c = (a + 2) % 3;
    double t = 2 * M_PI * rng_uniform(rng), ct = cos(t), st = sin(t);
    memset(R, 0, 9 * sizeof *R);
    R[3 * a + a] = 1;
    R[3 * b + b] = ct, R[3 * b + c] = -st;
    R[3 * c + b] = st, R[3 * c + c] = ct;
}

int pipeline_pair_gradient(Graph *g, DiffusionNet *net, const DfmConfig *cfg, const ShapeData *x, const ShapeData *y,
                           StepCache *cache, Rng *data_rng, PipelineStep *res, DfmError *err) {
    double t0 = dfm_now_ms();
    graph_reset(g);
    double Rx[9], Ry[9];
    bool rot = cfg->train.augment && cfg->model.input == CFG_INPUT_XYZ;
    if (rot) {
        random_rotation(Rx, cfg->train.augment_axis, data_rng);
        random_rotation(Ry, cfg->train.augment_axis, data_rng);
    }
    Tensor *fx, *fy;
    Tensor *a = pipeline_forward(g, net, x, rot ? Rx : NULL, &fx);
    Tensor *b = pipeline_forward(g, net, y, rot ? Ry : NULL, &fy);
    Tensor *cxy = NULL, *cyx = NULL;
    bool both = cfg->fmap.both_directions || cfg->loss.type == CFG_LOSS_UNSUPERVISED;
    if (a && b) {
        cxy = pipeline_fmap_layer(g, cfg, a, b, x->ops.evals, y->ops.evals);
        if (both) cyx = pipeline_fmap_layer(g, cfg, b, a, y->ops.evals, x->ops.evals);
    }
    Tensor *loss = NULL;
    memset(res, 0, sizeof *res);
    LossTermInputs in = {g, cfg, x, y, cxy, cyx, fx, fy, data_rng, cache};
    bool supervised = cfg->loss.type == CFG_LOSS_SUPERVISED;
    for (int t = 0; t < LOSS_N_TERMS && cxy && !g->err.failed; t++) {
        if (!loss_term_active(t, supervised, cfg->loss.weight)) continue;
        Tensor *wt = LOSS_TERMS[t].build(&in, cfg->loss.weight[t], &res->term[t]);
        loss = wt && loss ? ag_add(g, loss, wt) : wt;
    }
    if (!loss || g->err.failed)
        return dfm_error_set(err, "pair %s -> %s: %s", x->shape->name, y->shape->name,
                             g->err.failed ? g->err.msg : "loss not computed");
    res->total = loss->data[0];
    if (!isfinite(res->total))
        return dfm_error_set(err, "pair %s -> %s: the loss is %g; lower optim.lr or check the data", x->shape->name,
                             y->shape->name, res->total);
    double t1 = dfm_now_ms();
    if (graph_backward(g, loss)) return dfm_error_set(err, "backward: %s", g->err.msg);
    res->fwd_ms = t1 - t0;
    res->bwd_ms = dfm_now_ms() - t1;
    return 0;
}

int pipeline_train_step(Graph *g, DiffusionNet *net, Adam *opt, const DfmConfig *cfg, const ShapeData *x,
                        const ShapeData *y, StepCache *cache, Rng *data_rng, PipelineStep *res, DfmError *err) {
    if (pipeline_pair_gradient(g, net, cfg, x, y, cache, data_rng, res, err)) return -1;
    double t1 = dfm_now_ms();
    if (adam_step(opt)) {
        params_zero_grad(&net->params);
        return dfm_error_set(err, "pair %s -> %s: %s; lower optim.lr or check the data", x->shape->name,
                             y->shape->name, opt->err.msg);
    }
    params_zero_grad(&net->params);
    res->bwd_ms += dfm_now_ms() - t1;
    return 0;
}


// From the features: the point map, then (for ZoomOut or the caller's C) its functional map.
static int pair_pointmap_from_features(int *p2p, double *c_yx, const ShapeData *x, const ShapeData *y,
                                       const real *Fx, const real *Fy, int P, const DfmConfig *cfg, int k0, int k1,
                                       DfmError *err) {
    if (!Fx || !Fy) return dfm_error_set(err, "eval.pointmap: features needs the features of both shapes");
    const Shape *sx = x->shape, *sy = y->shape;
    if (pipeline_pointmap_from_features(p2p, Fx, sx->mesh.nv, Fy, sy->mesh.nv, P, err))
        return dfm_error_set(err, "pair %s -> %s: %s", sx->name, sy->name, err->msg);
    int kc = k1 > 0 ? k0 : cfg->fmap.k;
    if (k1 <= 0 && !c_yx) return 0;
    FmapBasis bx = pipeline_basis(x), by = pipeline_basis(y);
    double *c = malloc(sizeof(double) * (size_t)kc * (size_t)kc);
    if (!c) return dfm_error_set(err, "out of memory");
    // C_tgt→src of the map src → tgt (pointmap.h: fmap_C_from_pointmap(C_xy, p2p_yx, ...)).
    int rc = fmap_C_from_pointmap(c, p2p, kc, kc, &by, &bx, err);
    if (!rc && k1 > 0) {
        ZoomOutParams zp = {.k_init = k0, .k_final = k1, .step = 1, .n_samples = 0};
        rc = fmap_zoomout(c_yx, p2p, c, &by, &bx, &zp, err);
    } else if (!rc) {
        memcpy(c_yx, c, sizeof(double) * (size_t)kc * (size_t)kc);
    }
    free(c);
    return rc;
}

int pipeline_pair_pointmap(int *p2p, double *c_yx, Graph *g, const ShapeData *x, const ShapeData *y,
                           const real *A_data, const real *B_data, const real *Fx, const real *Fy, int P,
                           const DfmConfig *cfg, int k0, int k1, DfmError *err) {
    if (cfg->eval.pointmap == CFG_POINTMAP_FEATURES)
        return pair_pointmap_from_features(p2p, c_yx, x, y, Fx, Fy, P, cfg, k0, k1, err);
    int k = cfg->fmap.k;
    graph_reset(g);
    bool rec = g->record;
    g->record = false;
    Tensor *A = graph_const(g, k, P, (real *)A_data);
    Tensor *B = graph_const(g, k, P, (real *)B_data);
    // eval.fmap_mu: the regularisation of the map read here, not of training (or adaptation).
    double mu = cfg->eval.fmap_mu >= 0 ? cfg->eval.fmap_mu : cfg->fmap.mu;
    Tensor *cyx = pipeline_fmap_layer_mu(g, cfg, mu, B, A, y->ops.evals, x->ops.evals);  // (k, k): tgt → src
    // eval.fmap_symmetric: the other direction's C_src→tgt too; for an isometry both are
    // orthogonal and each is the other's transpose, so their mean averages out part of the error of either.
    Tensor *cxy = cyx && cfg->eval.fmap_symmetric ? pipeline_fmap_layer_mu(g, cfg, mu, A, B, x->ops.evals, y->ops.evals)
                                                  : NULL;  // (k, k): src → tgt
    g->record = rec;
    if (!cyx || (cfg->eval.fmap_symmetric && !cxy))
        return dfm_error_set(err, "pair %s -> %s: %s", x->shape->name, y->shape->name, g->err.msg);
    double *c = malloc(sizeof(double) * (size_t)k * (size_t)k);
    if (!c) return dfm_error_set(err, "out of memory");
    for (int e = 0; e < k * k; e++) c[e] = cyx->data[e];
    if (cxy)
        for (int r = 0; r < k; r++)
            for (int s = 0; s < k; s++) c[r * k + s] = 0.5 * ((double)cyx->data[r * k + s] + (double)cxy->data[s * k + r]);
    FmapBasis bx = pipeline_basis(x), by = pipeline_basis(y);
    int rc;
    if (k1 > 0) {
        if (k0 > k) {
            free(c);
            return dfm_error_set(err, "ZoomOut %d:%d starts above the map size fmap.k = %d", k0, k1, k);
        }
        // ZoomOut from the top-left k0 block of C (the lowest frequencies).
        double *c0 = malloc(sizeof(double) * (size_t)k0 * (size_t)k0);
        if (!c0) {
            free(c);
            return dfm_error_set(err, "out of memory");
        }
        for (int r = 0; r < k0; r++)
            for (int s = 0; s < k0; s++) c0[r * k0 + s] = c[r * k + s];
        ZoomOutParams zp = {.k_init = k0, .k_final = k1, .step = 1, .n_samples = 0};
        rc = fmap_zoomout(c_yx, p2p, c0, &by, &bx, &zp, err);
        free(c0);
    } else {
        rc = fmap_pointmap_from_C(p2p, c, k, k, &by, &bx, err);  // src vertex → tgt vertex
        if (!rc && c_yx) memcpy(c_yx, c, sizeof(double) * (size_t)k * (size_t)k);
    }
    free(c);
    return rc;
}

AdamConfig pipeline_adam_config(const DfmConfig *cfg, long total_steps) {
    AdamConfig a = adam_default_config();
    a.lr = cfg->optim.lr;
    a.beta1 = cfg->optim.beta1;
    a.beta2 = cfg->optim.beta2;
    a.eps = cfg->optim.eps;
    a.weight_decay = cfg->optim.weight_decay;
    a.decoupled = cfg->optim.type == CFG_OPTIM_ADAMW;
    a.schedule = cfg->optim.schedule == CFG_SCHED_STEP     ? LR_STEP
                 : cfg->optim.schedule == CFG_SCHED_COSINE ? LR_COSINE
                                                          : LR_CONSTANT;
    a.step_size = cfg->optim.step_size;
    a.gamma = cfg->optim.gamma;
    a.total_steps = total_steps;
    a.min_lr = cfg->optim.min_lr;
    return a;
}

int pipeline_zoomout_check(const DfmConfig *cfg, int k0, int k1, DfmError *err) {
    if (k1 <= 0) return 0;
    if (k0 < 1 || k1 < k0)
        return dfm_error_set(err, "ZoomOut %d:%d: expected K0:K1 with 1 <= K0 <= K1 (e.g. 30:100)", k0, k1);
    if (k0 > cfg->fmap.k)
        return dfm_error_set(err, "ZoomOut %d:%d starts above the network's map size fmap.k = %d", k0, k1,
                             cfg->fmap.k);
    if (k1 > cfg->model.k_eig)
        return dfm_error_set(err, "ZoomOut %d:%d needs %d eigenpairs; the model computes model.k_eig = %d", k0, k1,
                             k1, cfg->model.k_eig);
    return 0;
}

int pipeline_checkpoint_config(DfmConfig *cfg, const char *ckpt, DfmError *err) {
    char *yaml = NULL;
    if (checkpoint_read_config(ckpt, &yaml, err)) return -1;
    config_defaults(cfg);
    DfmError e = {0};
    int rc = config_load_string(cfg, yaml, strlen(yaml), ckpt, &e);
    free(yaml);
    if (rc) return dfm_error_set(err, "the config stored in %s: %s", ckpt, e.msg);
    return 0;
}

int pipeline_net_init_from(DiffusionNet *net, const DfmConfig *cfg, const char *path, DfmError *err) {
    DfmConfig *src = malloc(sizeof *src);  // large (its strings): not on the stack
    if (!src) return dfm_error_set(err, "out of memory (train.init %s)", path);
    DfmError e = {0};
    int rc = pipeline_checkpoint_config(src, path, &e);
    if (rc) {
        free(src);
        return dfm_error_set(err, "train.init: %s", e.msg);
    }
    const struct { const char *key; int have, want; } keys[] = {
        {"width", src->model.width, cfg->model.width},
        {"n_blocks", src->model.n_blocks, cfg->model.n_blocks},
        {"mlp_hidden", src->model.mlp_hidden, cfg->model.mlp_hidden},
        {"out_features", src->model.out_features, cfg->model.out_features},
        {"k_eig", src->model.k_eig, cfg->model.k_eig},
        {"n_descr", src->model.n_descr, cfg->model.n_descr},
    };
    rc = 0;
    if (src->model.input != cfg->model.input)
        rc = dfm_error_set(err, "train.init %s: its model.input is %s, this config's %s (the network reads other inputs)",
                           path, config_input_name(src->model.input), config_input_name(cfg->model.input));
    for (size_t i = 0; !rc && i < sizeof keys / sizeof keys[0]; i++)
        if (keys[i].have != keys[i].want)
            rc = dfm_error_set(err, "train.init %s: its model.%s is %d, this config's %d (the model sections must agree)",
                               path, keys[i].key, keys[i].have, keys[i].want);
    free(src);
    if (rc) return -1;
    if (checkpoint_load(path, &net->params, NULL, NULL, &e)) return dfm_error_set(err, "train.init: %s", e.msg);
    return 0;
}

int pipeline_model_open(PipelineModel *m, const char *ckpt, DfmError *err) {
    memset(m, 0, sizeof *m);
    graph_init(&m->g, 0, 1);
    m->g.training = false;
    m->g.record = false;
    if (pipeline_checkpoint_config(&m->cfg, ckpt, err)) return -1;
    if (pipeline_inference_config(&m->cfg, ckpt, err)) return -1;
    if (m->cfg.train.threads > 0) {
        omp_set_num_threads(m->cfg.train.threads);
        openblas_set_num_threads(m->cfg.train.threads);
    }
    if (diffusion_net_init(&m->net, pipeline_net_config(&m->cfg), pipeline_input_channels(&m->cfg), 0, err)) return -1;
    return checkpoint_load(ckpt, &m->net.params, NULL, NULL, err);
}

int pipeline_inference_config(DfmConfig *cfg, const char *name, DfmError *err) {
    if (cfg->eval.fmap_k > 0) cfg->fmap.k = cfg->eval.fmap_k;
    return config_validate(cfg, name, err);
}

int pipeline_model_set_fmap_k(PipelineModel *m, int k, DfmError *err) {
    if (k < 2 || k > m->cfg.model.k_eig)
        return dfm_error_set(err, "--fmap-k %d: the map's size must be in [2, model.k_eig = %d] (the eigenpairs the "
                                  "model's operators have)", k, m->cfg.model.k_eig);
    DfmConfig c = m->cfg;
    c.fmap.k = k;
    if (config_validate(&c, "(with --fmap-k)", err)) return -1;
    m->cfg = c;
    return 0;
}

int pipeline_model_set_fmap_solve(PipelineModel *m, double mu, int symmetric, DfmError *err) {
    DfmConfig c = m->cfg;
    if (mu >= 0) c.eval.fmap_mu = mu;
    if (symmetric >= 0) c.eval.fmap_symmetric = symmetric != 0;
    if (config_validate(&c, "(with --fmap-mu / --fmap-symmetric)", err)) return -1;
    m->cfg = c;
    return 0;
}

void pipeline_model_free(PipelineModel *m) {
    diffusion_net_free(&m->net);
    graph_free(&m->g);
    memset(m, 0, sizeof *m);
}

int pipeline_model_features(real **A_out, real **F_out, PipelineModel *m, const ShapeData *sd, DfmError *err) {
    *A_out = NULL;
    if (F_out) *F_out = NULL;
    size_t n = (size_t)m->cfg.fmap.k * (size_t)m->cfg.model.out_features;
    size_t nf = (size_t)sd->shape->mesh.nv * (size_t)m->cfg.model.out_features;
    graph_reset(&m->g);
    Tensor *f = NULL;
    Tensor *a = pipeline_forward(&m->g, &m->net, sd, NULL, &f);
    if (!a) return dfm_error_set(err, "shape %s: %s", sd->shape->name, m->g.err.msg);
    real *A = malloc(sizeof(real) * n), *F = F_out ? malloc(sizeof(real) * nf) : NULL;
    if (!A || (F_out && !F)) {
        free(A);
        free(F);
        return dfm_error_set(err, "shape %s: out of memory", sd->shape->name);
    }
    memcpy(A, a->data, sizeof(real) * n);
    if (F_out) memcpy(F, f->data, sizeof(real) * nf);
    *A_out = A;
    if (F_out) *F_out = F;
    return 0;
}

int pipeline_pointmap_from_features(int *p2p, const real *Fx, int nx, const real *Fy, int ny, int P, DfmError *err) {
    double *x = malloc(sizeof(double) * (size_t)nx * (size_t)P), *y = malloc(sizeof(double) * (size_t)ny * (size_t)P);
    if (!x || !y) {
        free(x);
        free(y);
        return dfm_error_set(err, "out of memory");
    }
    // Unit rows: the nearest neighbour is then the most cosine-similar feature.
    const real *src[2] = {Fx, Fy};
    double *dst[2] = {x, y};
    int n[2] = {nx, ny};
    for (int s = 0; s < 2; s++)
        for (int v = 0; v < n[s]; v++) {
            double nn = 0;
            for (int c = 0; c < P; c++) nn += (double)src[s][(size_t)v * P + c] * src[s][(size_t)v * P + c];
            double inv = nn > 0 ? 1 / sqrt(nn) : 0;
            for (int c = 0; c < P; c++) dst[s][(size_t)v * P + c] = src[s][(size_t)v * P + c] * inv;
        }
    int rc = fmap_nn_search(p2p, NULL, x, nx, P, y, ny, P, P, err);
    free(x);
    free(y);
    return rc;
}
