#include "nn/diffusion_net.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "autograd/ops.h"

DiffusionNetConfig diffusion_net_default_config(void) {
    DiffusionNetConfig c;
    memset(&c, 0, sizeof c);
    c.c_out = 128;
    c.width = 128;
    c.n_blocks = 4;
    c.mlp_hidden[0] = 128;
    c.mlp_hidden[1] = 128;
    c.n_mlp_hidden = 2;
    c.dropout = 0.5;
    c.k_eig = 128;
    c.with_gradient_features = true;
    c.fused = true;
    return c;
}

int diffusion_net_init(DiffusionNet *net, DiffusionNetConfig cfg, int c_in,
                       unsigned long long seed, DfmError *err) {
    memset(net, 0, sizeof *net);
    if (c_in <= 0 || cfg.c_out <= 0 || cfg.width <= 0 || cfg.n_blocks < 0 || cfg.k_eig <= 0)
        return dfm_error_set(err, "diffusion_net: sizes must be positive (c_in=%d c_out=%d width=%d "
                             "n_blocks=%d k_eig=%d)", c_in, cfg.c_out, cfg.width, cfg.n_blocks, cfg.k_eig);
    if (cfg.n_mlp_hidden < 0 || cfg.n_mlp_hidden > MLP_MAX_LAYERS - 1)
        return dfm_error_set(err, "diffusion_net: %d MLP hidden layers, must be 0..%d",
                             cfg.n_mlp_hidden, MLP_MAX_LAYERS - 1);
    for (int i = 0; i < cfg.n_mlp_hidden; i++)
        if (cfg.mlp_hidden[i] <= 0)
            return dfm_error_set(err, "diffusion_net: MLP hidden size %d is %d, must be positive", i,
                                 cfg.mlp_hidden[i]);
    if (!(cfg.dropout >= 0 && cfg.dropout < 1))
        return dfm_error_set(err, "diffusion_net: dropout %g must be in [0, 1)", cfg.dropout);
    net->cfg = cfg;
    net->c_in = c_in;
    params_init(&net->params);
    Rng rng;
    rng_seed(&rng, seed);
    if (linear_init(&net->first_lin, &net->params, "first_lin", c_in, cfg.width, true, &rng, err))
        goto fail;
    net->blocks = calloc((size_t)(cfg.n_blocks > 0 ? cfg.n_blocks : 1), sizeof *net->blocks);
    if (!net->blocks) {
        dfm_error_set(err, "diffusion_net: out of memory");
        goto fail;
    }
    for (int b = 0; b < cfg.n_blocks; b++) {
        char prefix[64];
        snprintf(prefix, sizeof prefix, "blocks.%d", b);
        if (diffusion_block_init(&net->blocks[b], &net->params, prefix, cfg.width, cfg.mlp_hidden,
                                 cfg.n_mlp_hidden, cfg.dropout, cfg.with_gradient_features, &rng, err))
            goto fail;
    }
    if (linear_init(&net->last_lin, &net->params, "last_lin", cfg.width, cfg.c_out, true, &rng, err))
        goto fail;
    return 0;
fail:
    diffusion_net_free(net);
    return -1;
}

void diffusion_net_free(DiffusionNet *net) {
    if (!net) return;
    params_free(&net->params);
    free(net->blocks);
    memset(net, 0, sizeof *net);
}

Tensor *diffusion_net_forward(Graph *g, DiffusionNet *net, const ShapeCtx *ctx, Tensor *x) {
    if (!g || g->err.failed || !x) return NULL;
    if (x->cols != net->c_in || x->rows != ctx->nv)
        return graph_fail(g, "diffusion_net", x, net->first_lin.weight,
                          "input features must be (V, c_in) for the shape's V and the network's c_in");
    if (ctx->k != net->cfg.k_eig) {
        dfm_error_set(&g->err, "diffusion_net: the shape context holds K=%d eigenpairs but the network "
                      "is configured for k_eig=%d; build the context with K=%d", ctx->k,
                      net->cfg.k_eig, net->cfg.k_eig);
        return NULL;
    }
    bool fused = net->cfg.fused;
    Tensor *h = fused ? linear_forward_fused(g, &net->first_lin, &x, 1, ACT_NONE, 0, NULL)
                      : linear_forward_ref(g, &net->first_lin, x);
    if (g->record) {
        for (int b = 0; b < net->cfg.n_blocks; b++)
            h = diffusion_block_forward(g, &net->blocks[b], ctx, h, fused);
    } else if (h && net->cfg.n_blocks > 0) {
        // Inference: no backward will read a block's intermediates, so each block runs above
        // an arena mark, its output is copied into the other of two (V, width) buffers below
        // the mark and everything above it is given back. Same kernels, same values.
        Tensor *other = graph_tensor(g, h->rows, h->cols, "diffusion_net");
        for (int b = 0; b < net->cfg.n_blocks && other; b++) {
            ArenaMark mark = arena_mark(&g->arena);
            Tensor *y = diffusion_block_forward(g, &net->blocks[b], ctx, h, fused);
            if (!y) return NULL;
            memcpy(other->data, y->data, sizeof(real) * tensor_numel(y));
            arena_rewind(&g->arena, mark);
            Tensor *t = h;
            h = other;
            other = t;
        }
        if (!other) return NULL;
    }
    return fused ? linear_forward_fused(g, &net->last_lin, &h, 1, ACT_NONE, 0, NULL)
                 : linear_forward_ref(g, &net->last_lin, h);
}

void diffusion_net_flops(const DiffusionNet *net, int V, int K, long nnz, int algorithm,
                         double *fwd, double *bwd) {
    const DiffusionNetConfig *c = &net->cfg;
    double Vd = V, C = c->width, nz = (double)nnz;
    double first = 2 * Vd * net->c_in * C, last = 2 * Vd * C * c->c_out;
    double f = first + last, b = first + 2 * last;
    for (int blk = 0; blk < c->n_blocks; blk++) {
        double diff = 2 * 2 * Vd * K * C;  // to and from the basis
        f += diff;
        b += diff;
        if (c->with_gradient_features) {
            if (algorithm == 0) {
                f += 2 * 2 * nz * C + 4 * 2 * Vd * C * C;
                b += 2 * 2 * nz * C + 8 * 2 * Vd * C * C;
            } else {
                // GEMM x_d [A_re, A_im]; per merged entry and channel 12 flops (g_x, g_y: 2
                // each, b_re, b_im: 4 each); backward the same sparse work and two GEMMs.
                f += 2 * Vd * C * 2 * C + 12 * nz * C;
                b += 2 * 2 * Vd * C * 2 * C + 12 * nz * C;
            }
        }
        int in = (c->with_gradient_features ? 3 : 2) * c->width;
        for (int i = 0; i <= c->n_mlp_hidden; i++) {
            int out = i < c->n_mlp_hidden ? c->mlp_hidden[i] : c->width;
            f += 2 * Vd * in * out;
            b += 2 * 2 * Vd * in * out;
            in = out;
        }
    }
    *fwd = f;
    *bwd = b;
}
