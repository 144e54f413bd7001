// Adam (Kingma & Ba, ICLR 2015, Algorithm 1, with bias correction) and AdamW (Loshchilov &
// Hutter, ICLR 2019: decoupled weight decay). The update follows PyTorch's torch.optim.Adam
// / AdamW so that runs can be compared: AdamW shrinks θ by (1 - lr·wd) before the Adam step;
// Adam with weight_decay adds wd·θ to the gradient. Arithmetic is in double, the moments
// are stored in `real`.
#include "autograd/adam.h"

#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

AdamConfig adam_default_config(void) {
    AdamConfig c = {0};
    c.lr = 1e-3;
    c.beta1 = 0.9;
    c.beta2 = 0.999;
    c.eps = 1e-8;
    c.weight_decay = 0;
    c.decoupled = 0;
    c.schedule = LR_CONSTANT;
    c.step_size = 1;
    c.gamma = 1;
    c.total_steps = 0;
    c.min_lr = 0;
    return c;
}

int adam_init(Adam *opt, ParamSet *ps, AdamConfig cfg) {
    memset(opt, 0, sizeof *opt);
    opt->cfg = cfg;
    opt->params = ps;
    int n = ps->n;
    opt->m = calloc(n ? (size_t)n : 1, sizeof *opt->m);
    opt->v = calloc(n ? (size_t)n : 1, sizeof *opt->v);
    if (!opt->m || !opt->v) {
        adam_free(opt);
        return -1;
    }
    opt->n = n;
    for (int i = 0; i < n; i++) {
        size_t k = tensor_numel(ps->items[i]);
        opt->m[i] = calloc(k, sizeof(real));
        opt->v[i] = calloc(k, sizeof(real));
        if (!opt->m[i] || !opt->v[i]) {
            adam_free(opt);
            return -1;
        }
    }
    return 0;
}

void adam_free(Adam *opt) {
    for (int i = 0; i < opt->n; i++) {
        if (opt->m) free(opt->m[i]);
        if (opt->v) free(opt->v[i]);
    }
    free(opt->m);
    free(opt->v);
    opt->m = opt->v = NULL;
    opt->n = 0;
}

// Schedules as in PyTorch's StepLR and CosineAnnealingLR, indexed by the number of
// updates already done (t = opt->step): the first update uses the base rate.
double adam_lr_at(const AdamConfig *c, long t) {
    switch (c->schedule) {
    case LR_STEP:
        if (c->step_size <= 0) return c->lr;
        return c->lr * pow(c->gamma, (double)(t / c->step_size));
    case LR_COSINE: {
        if (c->total_steps <= 0) return c->lr;
        double f = t >= c->total_steps ? 1.0 : (double)t / (double)c->total_steps;
        return c->min_lr + (c->lr - c->min_lr) * 0.5 * (1.0 + cos(M_PI * f));
    }
    case LR_CONSTANT:
    default:
        return c->lr;
    }
}

double adam_current_lr(const Adam *opt) { return adam_lr_at(&opt->cfg, opt->step); }

// Elements [j0, j1) of one parameter's update, in double (the moments stored in `real`).
static void adam_update(
    const AdamConfig *c, double lr, double bc1, double bc2, real *restrict th, const real *restrict gr,
    real *restrict m, real *restrict v, size_t j0, size_t j1) {
    double b1 = c->beta1, b2 = c->beta2, wd = c->weight_decay, eps = c->eps;
    double shrink = c->decoupled ? 1.0 - lr * wd : 1.0, l2 = c->decoupled ? 0.0 : wd;
    for (size_t j = j0; j < j1; j++) {
        double x = (double)th[j] * shrink, gj = (double)gr[j] + l2 * (double)th[j];
        real mj = (real)(b1 * m[j] + (1.0 - b1) * gj);
        real vj = (real)(b2 * v[j] + (1.0 - b2) * gj * gj);
        m[j] = mj;
        v[j] = vj;
        // Update from the stored (rounded) moments, so a restored state continues exactly.
        double mh = (double)mj / bc1, vh = (double)vj / bc2;
        th[j] = (real)(x - lr * mh / (sqrt(vh) + eps));
    }
}

// Index of the first non-finite entry of g[j0, j1), or SIZE_MAX (a flag pass that
// vectorises, then a scan only when something is wrong).
static size_t first_nonfinite(const real *g, size_t j0, size_t j1) {
    int bad = 0;
    for (size_t j = j0; j < j1; j++) bad |= !isfinite(g[j]);
    if (!bad) return SIZE_MAX;
    for (size_t j = j0; j < j1; j++)
        if (!isfinite(g[j])) return j;
    return SIZE_MAX;
}

// Below this many scalars in all the parameters the update runs on one thread.
#define ADAM_PARALLEL_MIN 65536

int adam_step(Adam *opt) {
    dfm_error_clear(&opt->err);
    // All parameters as one flat range [0, total) split evenly between the threads, so
    // the many small tensors and the few large ones share the work alike. Elementwise:
    // the same bits for any thread count.
    size_t total = 0;
    for (int i = 0; i < opt->n; i++) total += tensor_numel(opt->params->items[i]);
    const AdamConfig *c = &opt->cfg;
    double lr = adam_current_lr(opt);
    long t = opt->step + 1;
    double bc1 = 1.0 - pow(c->beta1, (double)t), bc2 = 1.0 - pow(c->beta2, (double)t);
    int nt = total < ADAM_PARALLEL_MIN ? 1 : omp_get_max_threads();
    if (nt > 64) nt = 64;
    size_t first_bad[64];
    const ParamSet *ps = opt->params;
#pragma omp parallel num_threads(nt)
    {
        int th = omp_get_thread_num(), T = omp_get_num_threads();
        size_t lo = total * (size_t)th / (size_t)T, hi = total * (size_t)(th + 1) / (size_t)T;
        // Pass 1: every gradient finite? (nothing is updated otherwise)
        size_t bad = SIZE_MAX, off = 0;
        for (int i = 0; i < opt->n && off < hi && bad == SIZE_MAX; i++) {
            const Tensor *p = ps->items[i];
            size_t k = tensor_numel(p), j0 = lo > off ? lo - off : 0, j1 = hi - off < k ? hi - off : k;
            if (j0 < j1) {
                size_t j = first_nonfinite(p->grad, j0, j1);
                if (j != SIZE_MAX) bad = off + j;
            }
            off += k;
        }
        first_bad[th] = bad;
#pragma omp barrier
        int ok = 1;
        for (int q = 0; q < T; q++) ok = ok && first_bad[q] == SIZE_MAX;
        // Pass 2: the update
        off = 0;
        for (int i = 0; ok && i < opt->n && off < hi; i++) {
            Tensor *p = ps->items[i];
            size_t k = tensor_numel(p), j0 = lo > off ? lo - off : 0, j1 = hi - off < k ? hi - off : k;
            if (j0 < j1) adam_update(c, lr, bc1, bc2, p->data, p->grad, opt->m[i], opt->v[i], j0, j1);
            off += k;
        }
        if (th == 0) nt = T;
    }
    for (int q = 0; q < nt; q++) {
        if (first_bad[q] == SIZE_MAX) continue;
        size_t g = first_bad[q];  // the lowest thread with a bad entry holds the first one
        int i = 0;
        while (g >= tensor_numel(ps->items[i])) g -= tensor_numel(ps->items[i++]);
        const Tensor *p = ps->items[i];
        return dfm_error_set(&opt->err, "adam: gradient of %s (%dx%d) contains %s at "
                             "(%d,%d); no parameter was updated (step %ld)",
                             p->name ? p->name : "?", p->rows, p->cols,
                             isnan(p->grad[g]) ? "NaN" : "Inf", (int)(g / p->cols),
                             (int)(g % p->cols), opt->step + 1);
    }
    opt->step = t;
    return 0;
}

int adam_state_tensors(const Adam *opt, int i, Tensor *m_out, Tensor *v_out) {
    if (i < 0 || i >= opt->n) return -1;
    const Tensor *p = opt->params->items[i];
    Tensor m = {.rows = p->rows, .cols = p->cols, .data = opt->m[i], .name = p->name};
    Tensor v = {.rows = p->rows, .cols = p->cols, .data = opt->v[i], .name = p->name};
    if (m_out) *m_out = m;
    if (v_out) *v_out = v;
    return 0;
}

int adam_state_copy(Adam *dst, const Adam *src) {
    if (dst->n != src->n) return -1;
    for (int i = 0; i < src->n; i++) {
        const Tensor *a = src->params->items[i], *b = dst->params->items[i];
        if (a->rows != b->rows || a->cols != b->cols) return -1;
    }
    for (int i = 0; i < src->n; i++) {
        size_t k = tensor_numel(src->params->items[i]) * sizeof(real);
        memcpy(dst->m[i], src->m[i], k);
        memcpy(dst->v[i], src->v[i], k);
    }
    dst->step = src->step;
    return 0;
}
