// Entropic optimal transport by Sinkhorn's algorithm in the log domain (Cuturi, "Sinkhorn
// distances", NeurIPS 2013; log-domain iterations as in Peyré & Cuturi, "Computational
// optimal transport", 2019, §4.4), with a fixed number of iterations and an exact backward
// through them (unrolled). Double precision, no autograd: the loss op of sinkhorn_loss.h
// builds on it.
//
// Given a log-kernel Z (n1, n2) (Z = −D/ε for a cost D and a temperature ε), uniform
// marginals (mass 1/n1 per row, 1/n2 per column) and T ≥ 0 iterations:
//     g⁰ = 0
//     for t = 1 .. T:  f^t_i = −LSE_j (Z_ij + g^{t−1}_j)          (rows of e^{Z+f+g} sum to 1)
//                      g^t_j = log(n1/n2) − LSE_i (Z_ij + f^t_i)   (columns sum to n1/n2)
//     P_ij = exp(Z_ij + f^{T+1}_i + g^T_j),  f^{T+1} = −LSE_j (Z_ij + g^T_j)
// so P = softmax_rows(Z + 1 g^Tᵀ) is exactly row-stochastic (a soft point map: each row a
// probability over the columns) and n1·P is the plan with the column marginal approached as
// T grows; T = 0 is the plain row softmax. Every log-sum-exp subtracts its maximum, so any
// ε > 0 works (no kernel underflow, the reason for the log domain).
//
// Backward, by reverse-mode differentiation of exactly these T iterations (not implicit
// differentiation at the fixed point): the gradient is that of the computed P, whatever T,
// so a gradient check in double passes for T = 1 as for T = 100; implicit differentiation
// would be exact only at convergence (and needs a (n1 + n2)² solve). The softmax matrices of
// every half-iteration are recomputed from Z and the saved potentials (2T + 1 vectors),
// so memory is O(n1·n2 + T(n1 + n2)) and backward costs about what forward does.
//   final row softmax S = Z + 1gᵀ:  S̄ = P ∘ (P̄ − rowsum(P̄ ∘ P) 1ᵀ),  Z̄ += S̄,  ḡ^T = colsum(S̄);
//   for t = T .. 1:
//     column step, Q_ij = exp(Z_ij + f^t_i + g^t_j − log(n1/n2)):  Z̄ −= Q ∘ (1 ḡ^tᵀ),  f̄^t = −Q ḡ^t;
//     row step,    R_ij = exp(Z_ij + f^t_i + g^{t−1}_j):           Z̄ −= R ∘ (f̄^t 1ᵀ),  ḡ^{t−1} = −Rᵀ f̄^t.
// Cost: forward 2T + 1 passes over the n1 × n2 matrix with one exp per entry (and a max
// pass each), backward 2T + 1 such passes. The exp is a vectorisable polynomial
// (fmap_exp_nonpositive); serial (the loss is small next to the network on 2 cores).
#ifndef DFM_FMAP_SINKHORN_H
#define DFM_FMAP_SINKHORN_H

#include <stddef.h>

// Inputs:  z (n1, n2) row-major, finite; n1, n2 ≥ 1; iters ≥ 0; scratch: 2·n2 doubles.
// Outputs: p (n1, n2) row-stochastic; f_hist (iters + 1, n1): f^1 .. f^{T+1};
//          g_hist (iters + 1, n2): g^0 .. g^T (keep both for the backward).
void fmap_sinkhorn_log(double *p, double *f_hist, double *g_hist, const double *z, int n1, int n2, int iters,
                       double *scratch);

// Inputs:  gp (n1, n2) = ∂ℓ/∂P; p, z, f_hist, g_hist as from fmap_sinkhorn_log;
//          scratch: 3·n2 doubles.
// Outputs: gz (n1, n2): ∂ℓ/∂Z ACCUMULATED (+=).
void fmap_sinkhorn_log_backward(double *gz, const double *gp, const double *p, const double *z, const double *f_hist,
                                const double *g_hist, int n1, int n2, int iters, double *scratch);

// x[i] = exp(x[i]) for x[i] ≤ 0 (tiny positive round-off is fine), relative error ≤ 5e-16
// against libm for x ≥ −700; x < −700 gives exp(−700) ≈ 1e-304, which every sum it enters
// treats as zero. Branch-free (GCC vectorises it with AVX2): Cody–Waite reduction
// x = n ln2 + r, |r| ≤ ln2/2, the degree-12 Taylor polynomial of e^r, 2^n put into the
// exponent bits.
void fmap_exp_nonpositive(double *x, size_t n);

#endif
