// Internal to src/autograd: helpers shared by the ops_*.c files and the backward
// functions that backward.c dispatches to. Not part of the public API.
#ifndef DFM_AUTOGRAD_OPS_INTERNAL_H
#define DFM_AUTOGRAD_OPS_INTERNAL_H

#include <stdbool.h>

#include "autograd/graph.h"
#include "autograd/ops.h"

// Elementwise loops run in parallel only above this many entries (below it the
// thread start-up costs more than the loop).
#define AG_PARALLEL_MIN 262144

// True when the op may run: no earlier error and every input non-NULL. A NULL input
// without an earlier error is recorded as an error naming the op, so it is never silent.
bool ag_inputs_ok(Graph *g, const char *op, Tensor *const *in, int n);

// Dispatches the backward of one tape entry by kind (backward.c).
void op_backward(Graph *g, TapeEntry *e);

// Backward of each built-in op, beside its forward in ops_*.c. Each accumulates (+=)
// into the gradients of the inputs that require them, from e->out->grad.
void ag_matmul_backward(Graph *g, TapeEntry *e);
void ag_add_backward(Graph *g, TapeEntry *e);
void ag_sub_backward(Graph *g, TapeEntry *e);
void ag_mul_backward(Graph *g, TapeEntry *e);
void ag_add_bias_backward(Graph *g, TapeEntry *e);
void ag_scale_backward(Graph *g, TapeEntry *e);
void ag_relu_backward(Graph *g, TapeEntry *e);
void ag_tanh_backward(Graph *g, TapeEntry *e);
void ag_exp_backward(Graph *g, TapeEntry *e);
void ag_dropout_backward(Graph *g, TapeEntry *e);
void ag_concat_cols_backward(Graph *g, TapeEntry *e);
void ag_slice_cols_backward(Graph *g, TapeEntry *e);
void ag_scale_rows_backward(Graph *g, TapeEntry *e);
void ag_spmm_backward(Graph *g, TapeEntry *e);
// The plain serial scatter dX += Sᵀ dY that ag_spmm_backward must match bit for bit.
void ag_spmm_backward_scatter(Graph *g, TapeEntry *e);
void ag_sum_backward(Graph *g, TapeEntry *e);
void ag_mean_backward(Graph *g, TapeEntry *e);
void ag_sqnorm_backward(Graph *g, TapeEntry *e);

#endif
