// ParamSet: named, long-lived tensors with owned data and gradients.
#include "autograd/params.h"

#include <stdlib.h>
#include <string.h>

#include "core/error.h"

void params_init(ParamSet *ps) { memset(ps, 0, sizeof *ps); }

static void tensor_free(Tensor *t) {
    if (!t) return;
    free(t->data);
    free(t->grad);
    free((char *)t->name);
    free(t);
}

void params_free(ParamSet *ps) {
    for (int i = 0; i < ps->n; i++) tensor_free(ps->items[i]);
    free(ps->items);
    params_init(ps);
}

Tensor *params_add(ParamSet *ps, const char *name, int rows, int cols) {
    DFM_ASSERT(name && *name, "params_add: a parameter needs a name");
    DFM_ASSERT(rows > 0 && cols > 0, "params_add: %s has shape (%dx%d)", name, rows, cols);
    DFM_ASSERT(!params_find(ps, name), "params_add: duplicate parameter name '%s'", name);
    if (ps->n == ps->cap) {
        int cap = ps->cap ? 2 * ps->cap : 16;
        Tensor **items = realloc(ps->items, (size_t)cap * sizeof *items);
        if (!items) return NULL;
        ps->items = items;
        ps->cap = cap;
    }
    size_t n = (size_t)rows * (size_t)cols;
    Tensor *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->rows = rows;
    t->cols = cols;
    t->data = calloc(n, sizeof(real));
    t->grad = calloc(n, sizeof(real));
    t->name = strdup(name);
    t->requires_grad = true;
    if (!t->data || !t->grad || !t->name) {
        tensor_free(t);
        return NULL;
    }
    ps->items[ps->n++] = t;
    return t;
}

Tensor *params_find(const ParamSet *ps, const char *name) {
    for (int i = 0; i < ps->n; i++)
        if (strcmp(ps->items[i]->name, name) == 0) return ps->items[i];
    return NULL;
}

size_t params_count(const ParamSet *ps) {
    size_t n = 0;
    for (int i = 0; i < ps->n; i++) n += tensor_numel(ps->items[i]);
    return n;
}

void params_zero_grad(ParamSet *ps) {
    for (int i = 0; i < ps->n; i++)
        memset(ps->items[i]->grad, 0, tensor_numel(ps->items[i]) * sizeof(real));
}

real *params_save(const ParamSet *ps) {
    size_t n = params_count(ps), o = 0;
    real *saved = malloc(sizeof(real) * (n ? n : 1));
    if (!saved) return NULL;
    for (int i = 0; i < ps->n; o += tensor_numel(ps->items[i]), i++)
        memcpy(saved + o, ps->items[i]->data, sizeof(real) * tensor_numel(ps->items[i]));
    return saved;
}

void params_restore(ParamSet *ps, const real *saved) {
    size_t o = 0;
    for (int i = 0; i < ps->n; o += tensor_numel(ps->items[i]), i++)
        memcpy(ps->items[i]->data, saved + o, sizeof(real) * tensor_numel(ps->items[i]));
}

void params_init_uniform(Tensor *t, double bound, Rng *rng) {
    size_t n = tensor_numel(t);
    for (size_t i = 0; i < n; i++) t->data[i] = (real)((2.0 * rng_uniform(rng) - 1.0) * bound);
}
