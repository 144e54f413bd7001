// The list of every op (see op_registry.h): one line per op.
#include "learn/op_registry.h"

#include <string.h>

#include "autograd/ops.h"
#include "fmap/ops/coupling.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/ops/losses.h"
#include "fmap/ops/multiplication_operators.h"
#include "fmap/ops/sinkhorn_loss.h"
#include "fmap/ops/wtfm_layer.h"
#include "nn/diffusion.h"
#include "nn/linear.h"
#include "nn/spatial_gradient.h"

static const OpDesc *const OPS[] = {
    // src/autograd (ops.h)
    &OP_MATMUL, &OP_ADD, &OP_SUB, &OP_MUL, &OP_ADD_BIAS, &OP_SCALE, &OP_RELU, &OP_TANH, &OP_EXP,
    &OP_DROPOUT, &OP_CONCAT_COLS, &OP_SLICE_COLS, &OP_SCALE_ROWS, &OP_SPMM, &OP_SUM, &OP_MEAN,
    &OP_SQNORM,
    // src/nn
    &OP_LINEAR_FUSED,                       // linear.h
    &OP_DIFFUSION_SPECTRAL,                 // diffusion.h
    &OP_GRADIENT_FEATURES,                  // spatial_gradient.h
    // src/fmap/ops
    &OP_FMAP_LAYER,                         // fmap_layer.h
    &OP_FMAP_LOSS_BIJECTIVITY,              // losses.h
    &OP_FMAP_LOSS_ORTHOGONALITY,
    &OP_FMAP_LOSS_LAPLACIAN_COMMUTATIVITY,
    &OP_FMAP_LOSS_DESCRIPTOR_COMMUTATIVITY,
    &OP_FMAP_LOSS_SUPERVISED,
    &OP_FMAP_MULTIPLICATION_OPERATORS,      // multiplication_operators.h
    &OP_FMAP_LOSS_COUPLING,                 // coupling.h
    &OP_WTFM_LAYER,                         // wtfm_layer.h
    &OP_FMAP_LOSS_SINKHORN,                 // sinkhorn_loss.h
};

int op_registry_count(void) { return (int)(sizeof OPS / sizeof OPS[0]); }

const OpDesc *op_registry_get(int i) { return i >= 0 && i < op_registry_count() ? OPS[i] : NULL; }

const OpDesc *op_registry_find(const char *name) {
    for (int i = 0; name && i < op_registry_count(); i++)
        if (strcmp(OPS[i]->name, name) == 0) return OPS[i];
    return NULL;
}
