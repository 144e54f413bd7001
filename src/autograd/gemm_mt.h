// GEMM split between the OpenMP threads by hand: one single-threaded BLAS call per
// thread on its own block of C, in one parallel region.
//
// Why: the network's GEMMs are small for a two-core BLAS (5000×128 by 128×128, or
// 128×128 outputs over 5000-long inner products). Measured here (OpenBLAS 0.3.21, 2
// threads, best of 100 interleaved, loaded machine): OpenBLAS's own threading gave 98–151
// GFLOP/s on these shapes, two independent single-threaded calls on halves of C 149–192.
// OpenBLAS (the OpenMP build) runs single-threaded inside a parallel region, so each
// thread's call is one core's worth of work with no synchronisation inside it.
//
// Split: C's rows when C is tall (op(A) rows), else C's columns; split points on
// multiples of 16 so every block keeps whole register tiles. Each entry of C is computed
// by exactly one call, so the result does not depend on how many threads run (given the
// same BLAS kernel). Small products, one thread, or a call from inside a parallel region:
// one plain BLAS call.
#ifndef DFM_AUTOGRAD_GEMM_MT_H
#define DFM_AUTOGRAD_GEMM_MT_H

#include "autograd/real.h"

// C (M, N) = alpha op(A) op(B) + beta C, row-major, as cblas_?gemm with CblasRowMajor:
// op(A) (M, K) from A stored (M, K) with lda, or (K, M) if ta; op(B) (K, N) from B stored
// (K, N) with ldb, or (N, K) if tb.
void real_gemm_mt(int ta, int tb, int M, int N, int K, real alpha, const real *A, int lda,
                  const real *B, int ldb, real beta, real *C, int ldc);

// The pieces, for kernels that split their own work the same way (a GEMM and its
// epilogue on each thread's rows, in one region):
// one plain BLAS call (single-threaded when called inside a parallel region);
void real_gemm_1(int ta, int tb, int M, int N, int K, real alpha, const real *A, int lda,
                 const real *B, int ldb, real beta, real *C, int ldc);
// the number of threads for `macs` multiply-adds split along a dimension of `span`, at
// least `min_span` each (1 inside a parallel region or for small work);
int gemm_mt_threads(long macs, int span, int min_span);
// the start of part t of T of [0, n), on a multiple of 16 (part T starts at n).
int gemm_mt_split(int n, int t, int T);

#endif
