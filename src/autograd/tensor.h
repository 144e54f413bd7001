// Tensors: 2-D row-major matrices of `real` (see real.h).
//
// A Tensor is a view: it owns nothing. Activation tensors and their gradients live in
// the Graph's arena (freed at once by graph_reset); parameters live in a ParamSet
// (params.h) for the life of the model. A vector is 1×C or V×1.
#ifndef DFM_AUTOGRAD_TENSOR_H
#define DFM_AUTOGRAD_TENSOR_H

#include <stdbool.h>
#include <stddef.h>

#include "autograd/real.h"

typedef struct Tensor {
    int rows, cols;
    real *data;          // (rows, cols) row-major
    real *grad;          // (rows, cols), or NULL until backward first touches it
    bool requires_grad;  // a parameter, or computed from one
    const char *name;    // parameters only (e.g. "blocks.2.mlp.0.weight"), else NULL
    bool grad_unset;     // grad allocated by backward, not yet written (graph_grad_store)
} Tensor;

static inline size_t tensor_numel(const Tensor *t) { return (size_t)t->rows * (size_t)t->cols; }

#endif
