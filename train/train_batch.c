#include "train/train_batch.h"

#include <stdlib.h>
#include <string.h>

#include "core/timer.h"

#define LOSS_ROW (1 + LOSS_N_TERMS)  // a slot's total, then its terms

int train_epoch_pairs(const Dataset *ds, uint64_t seed, long epoch, int **pairs, int *n, DfmError *err) {
    Rng r;
    rng_seed(&r, seed * 0x9E3779B97F4A7C15ULL ^ (uint64_t)(epoch + 1) * 0xBF58476D1CE4E5B9ULL);
    return dataset_train_pairs(ds, &r, pairs, n, err);
}

long train_batch_total_steps(const DfmConfig *cfg, int n_pairs) {
    if (cfg->train.epochs <= 0) return cfg->train.steps;
    long pairs = (long)cfg->train.epochs * n_pairs, b = cfg->train.batch;
    return (pairs + b - 1) / b;
}

int train_batch_init(TrainBatch *tb, const ParamSet *ps, DfmError *err) {
    tb->batch = tb->cfg->train.batch;
    tb->n_pairs = tb->ds->n_train * (tb->ds->n_train - 1);
    tb->epoch = -1;
    tb->pairs = NULL;
    tb->n_params = params_count(ps);
    tb->slot_lo = (int)dist_block_lo(tb->batch, tb->dist->size, tb->dist->rank);
    tb->slot_hi = (int)dist_block_lo(tb->batch, tb->dist->size, tb->dist->rank + 1);
    size_t own = (size_t)(tb->slot_hi - tb->slot_lo);
    tb->slot_grad = malloc((own ? own : 1) * tb->n_params * sizeof *tb->slot_grad);
    tb->slot_loss = malloc((own ? own : 1) * LOSS_ROW * sizeof *tb->slot_loss);
    tb->sum = malloc(tb->n_params * sizeof *tb->sum);
    tb->recv = malloc(tb->n_params * sizeof *tb->recv);
    tb->seeds = malloc((size_t)tb->batch * sizeof *tb->seeds);
    if (!tb->slot_grad || !tb->slot_loss || !tb->sum || !tb->recv || !tb->seeds) {
        train_batch_free(tb);
        return dfm_error_set(err, "out of memory (the gradients of %d pairs of %zu parameters: train.batch)",
                             tb->batch, tb->n_params);
    }
    return 0;
}

void train_batch_free(TrainBatch *tb) {
    free(tb->pairs);
    free(tb->slot_grad);
    free(tb->slot_loss);
    free(tb->sum);
    free(tb->recv);
    free(tb->seeds);
    tb->pairs = NULL, tb->slot_grad = NULL, tb->slot_loss = NULL, tb->sum = NULL, tb->recv = NULL, tb->seeds = NULL;
}

// Pair p of the run: (ix, iy).
static int pair_of(TrainBatch *tb, long p, int *ix, int *iy, DfmError *err) {
    long e = p / tb->n_pairs;
    if (e != tb->epoch) {
        free(tb->pairs);
        tb->pairs = NULL;
        int n;
        if (train_epoch_pairs(tb->ds, tb->cfg->train.seed, e, &tb->pairs, &n, err)) return -1;
        tb->epoch = e;
    }
    int q = (int)(p % tb->n_pairs);
    *ix = tb->pairs[2 * q], *iy = tb->pairs[2 * q + 1];
    return 0;
}

// The gradient of slot b alone into the parameter grads (zero on entry), its loss into res.
static int slot_gradient(TrainBatch *tb, Graph *g, DiffusionNet *net, long step, int b, Rng *data_rng,
                         PipelineStep *res, DfmError *err) {
    int ix, iy;
    if (pair_of(tb, step * tb->batch + b, &ix, &iy, err)) return -1;
    ShapeData tx, ty, *x, *y;
    if (tb->kept) {
        x = &tb->kept[ix];
        y = &tb->kept[iy];
    } else {
        if (pipeline_shape_prepare(&tx, tb->ds, ix, tb->cfg, tb->prov, tb->cache, err)) return -1;
        if (pipeline_shape_prepare(&ty, tb->ds, iy, tb->cfg, tb->prov, tb->cache, err)) {
            pipeline_shape_release(&tx, tb->prov);
            return -1;
        }
        x = &tx;
        y = &ty;
    }
    if (tb->orient) {
        x->orient = tb->orient[ix], y->orient = tb->orient[iy];
        x->n_orient = y->n_orient = PIPELINE_N_ORIENT;
    }
    int rc;
    if (tb->batch == 1) {
        rc = pipeline_pair_gradient(g, net, tb->cfg, x, y, tb->cache, data_rng, res, err);
    } else {
        Rng slot_rng, kept_dropout = g->rng;
        rng_seed(&slot_rng, tb->seeds[b]);
        rng_seed(&g->rng, tb->seeds[b] ^ 0xA0761D6478BD642FULL);
        rc = pipeline_pair_gradient(g, net, tb->cfg, x, y, tb->cache, &slot_rng, res, err);
        g->rng = kept_dropout;
    }
    if (!tb->kept) {
        pipeline_shape_release(&tx, tb->prov);
        pipeline_shape_release(&ty, tb->prov);
    }
    return rc;
}

static void grads_pack(real *out, const ParamSet *ps) {
    size_t off = 0;
    for (int i = 0; i < ps->n; i++) {
        size_t n = tensor_numel(ps->items[i]);
        memcpy(out + off, ps->items[i]->grad, n * sizeof *out);
        off += n;
    }
}

static void grads_unpack(ParamSet *ps, const real *in) {
    size_t off = 0;
    for (int i = 0; i < ps->n; i++) {
        size_t n = tensor_numel(ps->items[i]);
        memcpy(ps->items[i]->grad, in + off, n * sizeof *in);
        off += n;
    }
}

// Rank 0: the slots in slot order (its own, or received from their rank) added into tb->sum
// and divided by B; the mean loss into res. Ranks > 0: their slots sent to rank 0.
static int reduce_slots(TrainBatch *tb, PipelineStep *res, DfmError *err) {
    const Dist *d = tb->dist;
    size_t n = tb->n_params;
    if (d->rank != 0) {
        for (int b = tb->slot_lo; b < tb->slot_hi; b++) {
            int s = b - tb->slot_lo;
            if (dist_send(d, tb->slot_grad + (size_t)s * n, n * sizeof(real), 0, err) ||
                dist_send(d, tb->slot_loss + (size_t)s * LOSS_ROW, LOSS_ROW * sizeof(double), 0, err))
                return -1;
        }
        return 0;
    }
    double loss[LOSS_ROW], row_in[LOSS_ROW];
    for (int b = 0; b < tb->batch; b++) {
        const real *gb;
        const double *row;
        if (b < tb->slot_hi) {
            gb = tb->slot_grad + (size_t)(b - tb->slot_lo) * n;
            row = tb->slot_loss + (size_t)(b - tb->slot_lo) * LOSS_ROW;
        } else {
            int from = dist_block_owner(tb->batch, d->size, b);
            if (dist_recv(d, tb->recv, n * sizeof(real), from, err) ||
                dist_recv(d, row_in, sizeof row_in, from, err))
                return -1;
            gb = tb->recv;
            row = row_in;
        }
        if (b == 0) {
            memcpy(tb->sum, gb, n * sizeof *gb);
            memcpy(loss, row, sizeof loss);
        } else {
            for (size_t i = 0; i < n; i++) tb->sum[i] += gb[i];
            for (int t = 0; t < LOSS_ROW; t++) loss[t] += row[t];
        }
    }
    real nb = (real)tb->batch;
    for (size_t i = 0; i < n; i++) tb->sum[i] /= nb;
    res->total = loss[0] / tb->batch;
    for (int t = 0; t < LOSS_N_TERMS; t++) res->term[t] = loss[1 + t] / tb->batch;
    return 0;
}

int train_batch_step(TrainBatch *tb, Graph *g, DiffusionNet *net, Adam *opt, long step, Rng *data_rng,
                     PipelineStep *res, DfmError *err) {
    memset(res, 0, sizeof *res);
    if (tb->batch > 1)
        for (int b = 0; b < tb->batch; b++) tb->seeds[b] = rng_u64(data_rng);
    size_t n = tb->n_params;
    params_zero_grad(&net->params);
    for (int b = tb->slot_lo; b < tb->slot_hi; b++) {
        PipelineStep r;
        if (slot_gradient(tb, g, net, step, b, data_rng, &r, err)) {
            params_zero_grad(&net->params);
            return -1;
        }
        int s = b - tb->slot_lo;
        grads_pack(tb->slot_grad + (size_t)s * n, &net->params);
        params_zero_grad(&net->params);
        double *row = tb->slot_loss + (size_t)s * LOSS_ROW;
        row[0] = r.total;
        memcpy(row + 1, r.term, sizeof r.term);
        res->fwd_ms += r.fwd_ms;
        res->bwd_ms += r.bwd_ms;
    }
    double t0 = dfm_now_ms();
    if (reduce_slots(tb, res, err) || dist_bcast(tb->dist, tb->sum, n * sizeof *tb->sum, 0, err)) return -1;
    grads_unpack(&net->params, tb->sum);
    int arc = adam_step(opt);
    params_zero_grad(&net->params);
    if (arc)
        return dfm_error_set(err, "step %ld (%d pairs): %s; lower optim.lr or check the data", step + 1, tb->batch,
                             opt->err.msg);
    res->bwd_ms += dfm_now_ms() - t0;
    return 0;
}
