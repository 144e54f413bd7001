#include "autograd/gemm_mt.h"

#include <omp.h>

// Below this many multiply-adds the product runs as one call (a parallel region costs
// more than the work it shares).
#define GEMM_MT_MIN_MACS 2000000L
// Smallest block per thread along the split dimension.
#define GEMM_MT_MIN_ROWS 64
#define GEMM_MT_MIN_COLS 32

void real_gemm_1(int ta, int tb, int M, int N, int K, real alpha, const real *A, int lda,
                  const real *B, int ldb, real beta, real *C, int ldc) {
    real_gemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, M, N,
              K, alpha, A, lda, B, ldb, beta, C, ldc);
}

int gemm_mt_threads(long macs, int span, int min_span) {
    int T = omp_in_parallel() ? 1 : omp_get_max_threads();
    if (T > 1 && macs < GEMM_MT_MIN_MACS) T = 1;
    if (T > span / min_span) T = span / min_span;
    return T < 1 ? 1 : T;
}

int gemm_mt_split(int n, int t, int T) {
    if (t >= T) return n;
    int s = (int)((long)n * t / T);
    return s / 16 * 16;
}

void real_gemm_mt(int ta, int tb, int M, int N, int K, real alpha, const real *A, int lda,
                  const real *B, int ldb, real beta, real *C, int ldc) {
    int by_rows = M >= N;
    int T = gemm_mt_threads((long)M * N * K, by_rows ? M : N, by_rows ? GEMM_MT_MIN_ROWS : GEMM_MT_MIN_COLS);
    int span = by_rows ? M : N;
    if (T <= 1) {
        real_gemm_1(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
        return;
    }
#pragma omp parallel num_threads(T)
    {
        int t = omp_get_thread_num(), nt = omp_get_num_threads();
        int s0 = gemm_mt_split(span, t, nt), s1 = gemm_mt_split(span, t + 1, nt);
        if (s1 > s0) {
            if (by_rows)  // rows [s0, s1) of C: rows of op(A)
                real_gemm_1(ta, tb, s1 - s0, N, K, alpha, ta ? A + s0 : A + (size_t)s0 * lda, lda, B, ldb,
                      beta, C + (size_t)s0 * ldc, ldc);
            else  // columns [s0, s1) of C: columns of op(B)
                real_gemm_1(ta, tb, M, s1 - s0, K, alpha, A, lda, tb ? B + (size_t)s0 * ldb : B + s0, ldb,
                      beta, C + s0, ldc);
        }
    }
}
