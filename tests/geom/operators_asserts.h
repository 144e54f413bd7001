// cmocka assertions that two geom Operators (or parts of them) are equal byte for byte, shared by
// the tests of the operator cache and of the shape path (a cached, loaded or copied Operators must
// be exactly the one built). Include after <cmocka.h>.
#ifndef DFM_TESTS_GEOM_OPERATORS_ASSERTS_H
#define DFM_TESTS_GEOM_OPERATORS_ASSERTS_H

#include "geom/operators.h"

static inline void assert_same_sparse(const SparseD *a, const SparseD *b) {
    assert_int_equal(a->rows, b->rows);
    assert_int_equal(a->nnz, b->nnz);
    assert_memory_equal(a->rowptr, b->rowptr, sizeof(int) * (a->rows + 1));
    assert_memory_equal(a->colind, b->colind, sizeof(int) * a->nnz);
    assert_memory_equal(a->val, b->val, sizeof(double) * a->nnz);
}

// nv, k, area, mass (V), evals (K), evecs (V, K).
static inline void assert_same_spectrum(const Operators *a, const Operators *b) {
    assert_int_equal(a->nv, b->nv);
    assert_int_equal(a->k, b->k);
    assert_memory_equal(&a->area, &b->area, sizeof(double));
    assert_memory_equal(a->mass, b->mass, sizeof(double) * a->nv);
    assert_memory_equal(a->evals, b->evals, sizeof(double) * a->k);
    assert_memory_equal(a->evecs, b->evecs, sizeof(double) * a->nv * a->k);
}

// The spectrum, the frames (V, 3, 3), L, gradX and gradY.
static inline void assert_same_operators(const Operators *a, const Operators *b) {
    assert_same_spectrum(a, b);
    assert_memory_equal(a->frames, b->frames, sizeof(double) * 9 * a->nv);
    assert_same_sparse(&a->L, &b->L);
    assert_same_sparse(&a->gradX, &b->gradX);
    assert_same_sparse(&a->gradY, &b->gradY);
}

#endif
