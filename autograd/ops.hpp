// Every differentiable op of the engine. Each is one function, defined (forward, backward and a
// comment with formula, derivative and shapes) in the ops_*.cpp file named on its group below.
// No implicit broadcasting: shapes must match exactly, or a ShapeError names the op and shapes.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "autograd/tape.hpp"

SUHMO_BEGIN
namespace ad {

// ---- ops_matmul.cpp ------------------------------------------------------------------------
Var matmul(Var a, Var b);     ///< A B          (n,k)(k,m) -> (n,m)
Var matmul_nt(Var a, Var b);  ///< A B^T        (n,k)(m,k) -> (n,m)   (Linear: x W^T)
Var matmul_tn(Var a, Var b);  ///< A^T B        (k,n)(k,m) -> (n,m)
/// x W^T + 1 b in one node (the bias is the GEMM's starting value; no separate add pass).
/// x (n,k), W (m,k), b (1,m) -> (n,m).
Var linear(Var x, Var w, Var b);
/// leaky_relu(x W^T + 1 b, slope) in one node, slope >= 0: the pre-activation is neither kept
/// nor given a gradient buffer (an MLP's hidden layers; half their tape memory).
Var linear_leaky_relu(Var x, Var w, Var b, Real slope);

// ---- ops_elementwise.cpp -------------------------------------------------------------------
Var add(Var a, Var b);            ///< a + b, same shapes
Var sub(Var a, Var b);            ///< a - b
Var mul(Var a, Var b);            ///< a * b (Hadamard)
Var scale(Var a, Real s);         ///< s a
Var add_scalar(Var a, Real s);    ///< a + s
Var add_rowvec(Var x, Var b);     ///< x + 1 b   (R,C) + (1,C): a bias on every row
Var mul_rowvec(Var x, Var g);     ///< x * 1 g   (R,C) * (1,C): a per-column gain
Var sigmoid(Var x);
Var tanh(Var x);
Var relu(Var x);
Var leaky_relu(Var x, Real slope);
Var exp(Var x);
Var log(Var x);
Var square(Var x);

// ---- ops_reduce.cpp ------------------------------------------------------------------------
Var sum_all(Var x);        ///< (R,C) -> (1,1)
Var mean_all(Var x);       ///< (R,C) -> (1,1)
Var sum_over_rows(Var x);  ///< column sums   (R,C) -> (1,C)
Var mean_over_rows(Var x); ///< column means  (R,C) -> (1,C)
Var sum_over_cols(Var x);  ///< row sums      (R,C) -> (R,1)
Var mean_over_cols(Var x); ///< row means     (R,C) -> (R,1)
/// Replaces `count` values, in place, by their mean over the processes that share a batch's rows
/// (data-parallel training); empty: one process.
using ProcessMean = std::function<void(Real* values, std::size_t count)>;
Var batch_mean_over_rows(Var x, const ProcessMean& across);  ///< column means of the whole batch  (R,C) -> (1,C)

// ---- ops_shape.cpp -------------------------------------------------------------------------
Var concat_cols(const std::vector<Var>& parts);  ///< [a b c]  same rows
Var concat_rows(const std::vector<Var>& parts);  ///< [a; b; c] same cols
Var slice_rows(Var x, Index first, Index count);
Var slice_cols(Var x, Index first, Index count);
/// out.row(i) = x.row(index[i]); `index` must outlive the backward pass (keep it in the arena or
/// in the caller's storage). Windows of sequences are gathers.
Var gather_rows(Var x, const Index* index, Index count);
Var transpose(Var x);
Var reshape(Var x, Index rows, Index cols);  ///< same row-major element order

// ---- ops_pair.cpp: pair ops of SUHMo (rows 2k and 2k+1 are the two members of pair k) ------
Var pair_max(Var x);     ///< batch-pool: max of rows 2k,2k+1 written to both    (B,C) -> (B,C)
Var pair_reduce(Var x);  ///< the same max, one row per pair                    (B,C) -> (B/2,C)
Var pair_swap(Var x);    ///< row 2k <-> row 2k+1 (partner's rows, batch-cross attention)

// ---- ops_nn.cpp ----------------------------------------------------------------------------
/// Row softmax; with `causal`, entry (i,j) is masked out when j > i + offset.
Var softmax_rows(Var x, bool causal = false, Index offset = 0);
/// Layer norm over each row with gain and bias (1,C): fused forward/backward.
Var layer_norm(Var x, Var gain, Var bias, Real eps = Real(1e-5));
/// Single-head scaled dot-product attention for `batch` independent sequences stacked
/// batch-major: row b*T_q + t of q. q (B*Tq, d), k and v (B*Tk, d) -> (B*Tq, dv).
/// With `causal`, query t attends to keys j <= t + (Tk - Tq).
Var attention(Var q, Var k, Var v, Index batch, bool causal);

// ---- ops_geometry.cpp: batches of 2-D point sets, rows x0,y0,x1,y1,... --------------------
/// Per-row similarity e^s R(θ) p + t of every point; pose (B,4) = [s, θ, t_x, t_y].
/// points (B,2N), pose (B,4) -> (B,2N).
Var similarity_transform(Var points, Var pose);

// ---- ops_loss.cpp --------------------------------------------------------------------------
Var hinge_real(Var scores);  ///< mean relu(1 - s): the D loss on real samples
Var hinge_fake(Var scores);  ///< mean relu(1 + s): the D loss on generated samples
Var mse(Var a, Var b);       ///< mean (a - b)^2

// ---- ops_variational.cpp: diagonal Gaussians given by a mean and a log-variance -----------
/// mu + e^(logvar/2) * eps: a reparameterised sample; eps ~ N(0, I) is drawn by the caller.
/// mu, logvar, eps (R,C) -> (R,C).
Var gaussian_sample(Var mu, Var logvar, Var eps);
/// KL(N(mu, e^logvar) || N(0, I)), summed over columns, averaged over rows: (R,C) x2 -> (1,1).
Var kl_standard_normal(Var mu, Var logvar);
/// KL(N(mu_q, e^logvar_q) || N(mu_p, e^logvar_p)), summed over columns, averaged over rows.
/// Four (R,C) -> (1,1).
Var kl_diag_gaussians(Var mu_q, Var logvar_q, Var mu_p, Var logvar_p);

// Convenience compositions (no new backward).
inline Var neg(Var a) { return scale(a, Real(-1)); }

}  // namespace ad
SUHMO_END
