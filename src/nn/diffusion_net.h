// DiffusionNet (Sharp, Attaiki, Crane, Ovsjanikov, TOG 2022): a linear layer
// C_in → width, N blocks (diffusion_block.h), a linear layer width → C_out; no final
// activation (the reference's default). Defaults as the reference code:
// width 128, 4 blocks, MLP hidden [128, 128], dropout 0.5, 128 outputs, K = 128.
//
// Parameter names (stable, for checkpoints): "first_lin.weight" (C_in, width),
// "first_lin.bias", "blocks.<b>.diffusion.time" (1, width),
// "blocks.<b>.gradient_features.A_re"/"A_im" (width, width),
// "blocks.<b>.mlp.<i>.weight"/"bias", "last_lin.weight" (width, C_out), "last_lin.bias".
// Weights are (in, out): W_dfm = W_torchᵀ (linear.h).
// Training vs evaluation: g->training switches dropout on/off.
#ifndef DFM_NN_DIFFUSION_NET_H
#define DFM_NN_DIFFUSION_NET_H

#include <stdbool.h>

#include "autograd/params.h"
#include "nn/diffusion_block.h"
#include "nn/linear.h"
#include "nn/shape_ctx.h"

typedef struct DiffusionNetConfig {
    int c_out;       // P output features (128)
    int width;       // C (128)
    int n_blocks;    // 4
    int mlp_hidden[MLP_MAX_LAYERS - 1];  // {128, 128}
    int n_mlp_hidden;                    // 2
    double dropout;  // 0.5; 0 disables dropout
    int k_eig;       // K eigenpairs the shape contexts must hold (128)
    bool with_gradient_features;  // true
    bool fused;      // true: fused kernels; false: reference compositions of built-in ops
} DiffusionNetConfig;

typedef struct DiffusionNet {
    DiffusionNetConfig cfg;
    int c_in;
    ParamSet params;  // owns every parameter
    Linear first_lin, last_lin;
    DiffusionBlock *blocks;  // (n_blocks)
} DiffusionNet;

DiffusionNetConfig diffusion_net_default_config(void);

// c_in: columns of the input features (inferred by the caller from them, e.g. 3 for
// xyz, 16 for HKS). Parameters initialised from a Rng seeded with seed.
// Returns 0 or -1 with err set (bad sizes, out of memory).
int diffusion_net_init(DiffusionNet *net, DiffusionNetConfig cfg, int c_in,
                       unsigned long long seed, DfmError *err);
void diffusion_net_free(DiffusionNet *net);

// x (V, c_in) on the shape of ctx (ctx->k must equal cfg.k_eig) -> (V, c_out).
// Memory: with g->record (training) every block's intermediates stay in the arena for the
// backward (about 9 (V, width) tensors per block, 37.7 for 4 blocks: 19 KB per vertex in
// float at width 128). Without (inference: g->record false) each block's intermediates are
// given back after the block and only its output is kept, so the arena peaks at 7 (V, width)
// tensors whatever the number of blocks (3.5 KB per vertex; test_diffusion_net_inference,
// bench/diffusionnet_memory.c); the values are the same bit for bit (the same kernels on the
// same data).
Tensor *diffusion_net_forward(Graph *g, DiffusionNet *net, const ShapeCtx *ctx, Tensor *x);

// FLOPs (a multiply-add counts 2) of one forward and one backward, counted analytically for
// V vertices, K eigenpairs and nnz entries in the merged gradX/gradY pattern.
// algorithm 0: the reference's algorithm (spmm gradX, gradY; four V×C·C×C GEMMs for the
// complex rotation); 1: dfm's fused kernels (one V×C·C×2C GEMM, then the sparse pass).
// Backward counts both GEMMs of every weighted layer (input and weight gradient), one
// (weight gradient) for the first layer, two for the diffusion (Φ is constant).
void diffusion_net_flops(const DiffusionNet *net, int V, int K, long nnz, int algorithm,
                         double *fwd, double *bwd);

#endif
