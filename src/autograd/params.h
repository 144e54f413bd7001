// Parameters: long-lived named tensors of a model, with their gradients.
//
// A ParamSet owns the data and gradient of every parameter (malloc'd, freed by
// params_free). Names are stable and readable ("blocks.2.mlp.0.weight") so checkpoints
// can be inspected and matched by name.
#ifndef DFM_AUTOGRAD_PARAMS_H
#define DFM_AUTOGRAD_PARAMS_H

#include <stddef.h>

#include "autograd/tensor.h"
#include "core/rng.h"

typedef struct ParamSet {
    Tensor **items;  // (n) each with data, grad and name owned by the set
    int n, cap;
} ParamSet;

void params_init(ParamSet *ps);
void params_free(ParamSet *ps);
// Adds a zero-initialised (rows, cols) parameter; name is copied. NULL on OOM.
Tensor *params_add(ParamSet *ps, const char *name, int rows, int cols);
Tensor *params_find(const ParamSet *ps, const char *name);
size_t params_count(const ParamSet *ps);  // total number of scalars
void params_zero_grad(ParamSet *ps);
// A copy of every parameter's values (params_count scalars, in set order), malloc'd; NULL on
// OOM. params_restore writes such a copy back (same set). For work that must leave the weights
// as they were (validation clamps diffusion times in place; test-time adaptation trains a copy).
real *params_save(const ParamSet *ps);
void params_restore(ParamSet *ps, const real *saved);
// PyTorch's nn.Linear default: uniform in ±1/sqrt(fan_in).
void params_init_uniform(Tensor *t, double bound, Rng *rng);

#endif
