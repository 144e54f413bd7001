#include "nn/linear.h"

#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "autograd/ops.h"
#include "nn/fast_math.h"

int linear_init(Linear *l, ParamSet *ps, const char *prefix, int in, int out, bool with_bias,
                Rng *rng, DfmError *err) {
    memset(l, 0, sizeof *l);
    if (in <= 0 || out <= 0)
        return dfm_error_set(err, "linear %s: sizes must be positive, got in=%d out=%d", prefix, in, out);
    char name[256];
    l->in = in;
    l->out = out;
    double bound = 1.0 / sqrt((double)in);
    snprintf(name, sizeof name, "%s.weight", prefix);
    l->weight = params_add(ps, name, in, out);
    if (!l->weight) return dfm_error_set(err, "linear %s: out of memory", prefix);
    params_init_uniform(l->weight, bound, rng);
    if (with_bias) {
        snprintf(name, sizeof name, "%s.bias", prefix);
        l->bias = params_add(ps, name, 1, out);
        if (!l->bias) return dfm_error_set(err, "linear %s: out of memory", prefix);
        params_init_uniform(l->bias, bound, rng);
    }
    return 0;
}

Tensor *linear_forward_ref(Graph *g, const Linear *l, Tensor *x) {
    Tensor *y = ag_matmul(g, x, l->weight, 0, 0);
    return l->bias ? ag_add_bias(g, y, l->bias) : y;
}

// ---- counter-based dropout mask ----
// A 32-bit integer hash (murmur3's finaliser, then a second mix with the seed's high
// word): every element index gives an independent-looking 24-bit uniform number.
static inline uint32_t drop_hash(uint32_t lo, uint32_t hi, uint32_t idx) {
    uint32_t h = idx * 0x9E3779B1u + lo;
    h ^= h >> 16;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
    h *= 0xC2B2AE35u;
    h ^= h >> 16;
    h ^= hi;
    h *= 0x27D4EB2Fu;
    h ^= h >> 15;
    return h;
}

// 1.0 when the 24-bit hash h ≥ thr (both < 2^25), else 0.0, without a branch.
static inline real keep_factor(uint32_t h, uint32_t thr) {
    return (real)(int32_t)(1 + (((int32_t)h - (int32_t)thr) >> 31));
}

static inline uint32_t drop_threshold(double p) {
    double t = p * 16777216.0;  // 2^24
    return t >= 16777216.0 ? 16777216u : (uint32_t)t;
}

bool linear_dropout_keep(unsigned long long seed, size_t idx, double p) {
    return (drop_hash((uint32_t)seed, (uint32_t)(seed >> 32), (uint32_t)idx) >> 8) >= drop_threshold(p);
}

// ---- fused op ----
typedef struct LinearAux {
    int n_parts;
    int act;
    int has_bias, has_res;
    int dropout_on;
    double p;
    unsigned long long seed;
} LinearAux;

static void linear_fused_backward(Graph *g, TapeEntry *e);
static const CustomOp LINEAR_FUSED_OP = {"linear_fused", linear_fused_backward};

Tensor *linear_forward_fused(Graph *g, const Linear *l, Tensor *const *parts, int n_parts,
                             Activation act, double dropout_p, Tensor *residual) {
    const char *op = "linear_fused";
    if (!g || g->err.failed) return NULL;
    if (n_parts < 1 || n_parts > 5) return graph_fail(g, op, NULL, NULL, "need 1..5 input parts");
    for (int p = 0; p < n_parts; p++)
        if (!parts[p]) return NULL;
    int R = parts[0]->rows, cin = 0;
    for (int p = 0; p < n_parts; p++) {
        if (parts[p]->rows != R) return graph_fail(g, op, parts[0], parts[p], "parts must have equal rows");
        cin += parts[p]->cols;
    }
    if (cin != l->in) return graph_fail(g, op, parts[0], l->weight, "input columns must sum to weight rows");
    if (!(dropout_p >= 0 && dropout_p < 1)) return graph_fail(g, op, NULL, NULL, "dropout p must be in [0, 1)");
    int dropout_on = g->training && dropout_p > 0;
    if (residual) {
        if (residual->rows != R || residual->cols != l->out)
            return graph_fail(g, op, residual, l->weight, "residual must be (rows, out)");
        if (act != ACT_NONE || dropout_on)
            return graph_fail(g, op, residual, NULL, "a residual needs act = none and no dropout");
    }
    Tensor *y = graph_tensor(g, R, l->out, op);  // (R, out)
    if (!y) return NULL;
    int N = l->out;
    const real *W = l->weight->data;  // (in, out)
    int r0 = 0;
    for (int p = 0; p < n_parts; p++) {
        int c = parts[p]->cols;
        real_gemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, R, N, c, 1, parts[p]->data, c,
                  W + (size_t)r0 * N, N, p == 0 ? 0 : 1, y->data, N);
        r0 += c;
    }
    unsigned long long seed = dropout_on ? rng_u64(&g->rng) : 0;
    uint32_t lo = (uint32_t)seed, hi = (uint32_t)(seed >> 32), thr = drop_threshold(dropout_p);
    real scale = dropout_on ? (real)(1.0 / (1.0 - dropout_p)) : 1;
    const real *b = l->bias ? l->bias->data : NULL;
    const real *res = residual ? residual->data : NULL;
    real *yd = y->data;
    int relu = act == ACT_RELU;
#pragma omp parallel for schedule(static) if ((size_t)R * N > NN_PARALLEL_MIN)
    for (int i = 0; i < R; i++) {
        real *row = yd + (size_t)i * N;
        if (b)
            for (int j = 0; j < N; j++) row[j] += b[j];
        if (relu)
            for (int j = 0; j < N; j++) row[j] = row[j] > 0 ? row[j] : 0;
        if (dropout_on) {
            uint32_t base = (uint32_t)((size_t)i * N);
            for (int j = 0; j < N; j++) {
                // branch-free so the loop vectorises (AVX2 32-bit multiplies)
                uint32_t h = drop_hash(lo, hi, base + (uint32_t)j) >> 8;
                row[j] = row[j] * (keep_factor(h, thr) * scale);
            }
        }
        if (res)
            for (int j = 0; j < N; j++) row[j] += res[(size_t)i * N + j];
    }
    bool rg = l->weight->requires_grad || (l->bias && l->bias->requires_grad) ||
              (residual && residual->requires_grad);
    for (int p = 0; p < n_parts; p++) rg = rg || parts[p]->requires_grad;
    y->requires_grad = rg;
    Tensor *in[8];
    int n_in = 0;
    for (int p = 0; p < n_parts; p++) in[n_in++] = parts[p];
    in[n_in++] = l->weight;
    if (l->bias) in[n_in++] = l->bias;
    if (residual) in[n_in++] = residual;
    TapeEntry *e = graph_record_custom(g, &LINEAR_FUSED_OP, y, in, n_in);
    if (e) {
        LinearAux *aux = arena_alloc(&g->arena, sizeof *aux);
        if (!aux) return graph_fail(g, op, y, NULL, "out of memory");
        *aux = (LinearAux){n_parts, act, l->bias != NULL, residual != NULL, dropout_on, dropout_p, seed};
        e->aux = aux;
    }
    return y;
}

static void linear_fused_backward(Graph *g, TapeEntry *e) {
    const LinearAux *a = e->aux;
    Tensor *y = e->out;
    int R = y->rows, N = y->cols;
    Tensor *W = e->in[a->n_parts];
    Tensor *bias = a->has_bias ? e->in[a->n_parts + 1] : NULL;
    Tensor *res = a->has_res ? e->in[a->n_parts + 1 + a->has_bias] : NULL;
    const real *dy = y->grad;  // (R, N)
    // One pass over the rows of dy gives: dpre = d(pre-activation), dy through dropout
    // and ReLU (dpre = dy without them); the bias gradient's column sums of dpre, as
    // per-thread partial sums over row ranges added in thread order (deterministic for a
    // fixed thread count); and the residual's gradient dy.
    int need_d = a->act == ACT_RELU || a->dropout_on;
    real *d = need_d ? arena_alloc(&g->arena, sizeof(real) * (size_t)R * N) : NULL;  // (R, N)
    real *db = bias && bias->requires_grad ? graph_grad(g, bias) : NULL;              // (1, N)
    bool res_store = false;
    real *dr = res && res->requires_grad ? graph_grad_store(g, res, &res_store) : NULL;  // (R, N)
    int nt = (size_t)R * N < NN_PARALLEL_MIN ? 1 : omp_get_max_threads();
    real *part = db ? arena_calloc(&g->arena, sizeof(real) * (size_t)nt * N) : NULL;  // (nt, N)
    if ((need_d && !d) || (db && !part) || g->err.failed) {
        graph_fail(g, "linear_fused backward", y, NULL, "out of memory");
        return;
    }
    const real *dpre = need_d ? d : dy;
    if (need_d || db || dr) {
        const real *yd = y->data;
        real scale = a->dropout_on ? (real)(1.0 / (1.0 - a->p)) : 1;
        uint32_t lo = (uint32_t)a->seed, hi = (uint32_t)(a->seed >> 32), thr = drop_threshold(a->p);
        int relu = a->act == ACT_RELU, drop = a->dropout_on;
#pragma omp parallel num_threads(nt)
        {
            int t = omp_get_thread_num(), T = omp_get_num_threads();
            int i0 = (int)((long)R * t / T), i1 = (int)((long)R * (t + 1) / T);
            real *acc = part ? part + (size_t)t * N : NULL;
            for (int i = i0; i < i1; i++) {
                size_t o = (size_t)i * N;
                if (relu) {
                    // With ReLU, kept and positive ⟺ y > 0, so the mask is read off y.
                    for (int j = 0; j < N; j++) d[o + j] = (yd[o + j] > 0 ? scale : 0) * dy[o + j];
                } else if (drop) {
                    for (int j = 0; j < N; j++) {
                        uint32_t h = drop_hash(lo, hi, (uint32_t)(o + j)) >> 8;
                        d[o + j] = dy[o + j] * (keep_factor(h, thr) * scale);
                    }
                }
                if (acc)
                    for (int j = 0; j < N; j++) acc[j] += dpre[o + j];
                if (dr && res_store)
                    memcpy(dr + o, dy + o, sizeof(real) * (size_t)N);
                else if (dr)
                    for (int j = 0; j < N; j++) dr[o + j] += dy[o + j];
            }
        }
    }
    if (db)
        for (int t = 0; t < nt; t++)
            for (int j = 0; j < N; j++) db[j] += part[(size_t)t * N + j];
    real *dW = W->requires_grad ? graph_grad(g, W) : NULL;
    if (W->requires_grad && !dW) return;
    int r0 = 0;
    for (int p = 0; p < a->n_parts; p++) {
        Tensor *x = e->in[p];
        int c = x->cols;
        if (dW)
            real_gemm(CblasRowMajor, CblasTrans, CblasNoTrans, c, N, R, 1, x->data, c, dpre, N, 1,
                      dW + (size_t)r0 * N, N);
        bool store = false;
        real *dx = x->requires_grad ? graph_grad_store(g, x, &store) : NULL;
        if (dx)
            real_gemm(CblasRowMajor, CblasNoTrans, CblasTrans, R, c, N, 1, dpre, N,
                      W->data + (size_t)r0 * N, N, store ? 0 : 1, dx, c);
        r0 += c;
    }
}
