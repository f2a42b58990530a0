// Velocity moment matching: an auxiliary generator loss that is NOT in the paper or the authors'
// code (`suhmo train --lambda-speed LAMBDA`; see docs/training.md for why and what it measured).
//
// A deterministic, autoregressive G trained with an L2 term and Lipschitz discriminators tends to
// settle on slow, average motion (measured: 0.2-0.3x the data's speed), and a G pushed to move
// can move with a bias (a steady zoom or pan that adds up over hundreds of frames). This term
// compares the first and second moments of generated per-frame velocities along fixed directions
// P (the principal directions of real velocities) with the data's: mean ~0 and second moment r_k.
//   c = V P            (N, K) coefficients of the velocities V (N, 136) on P (136, K)
//   m_k = mean_rows c_k^2,   mu_k = mean_rows c_k
//   L = mean_k [ (log(m_k + e_k) - log(r_k + e_k))^2 + mu_k^2 / r_k ],    e_k = 0.01 r_k
//   dL/dc_nk = (1/K) [ 2 (log ratio)_k / (m_k + e_k) * 2 c_nk / N + 2 mu_k / (r_k N) ]
// The log makes the second-moment part scale-free: a mode moving at half its real speed costs as
// much as one at twice it, whatever its energy; e_k keeps a mode G does not move at all finite.
// The mean part is in units of the mode's real r.m.s.: a bias of 0.3 r.m.s. costs 0.09.
// (The data's mean velocity along each direction is taken as zero: real windows have no
// preferred direction of drift, and their measured mean is within noise of it.)
#pragma once

#include <vector>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace losses {

using ad::Var;

/// Displacements over `lag` frames, x_t - x_{t-lag}, of a list of positions (B, 136), stacked:
/// (B (T-lag), 136). Lag 1 gives the per-frame velocities.
Var stacked_displacements(const std::vector<Var>& positions, int lag);
/// Per-frame velocities x_t - x_{t-1}: stacked_displacements(positions, 1).
Var stacked_velocities(const std::vector<Var>& positions);

/// L above. `directions` (D, K) and `real_moments` (1, K, all > 0) are constants. m and mu are
/// moments of the whole batch: with `across`, of every process's rows (ad::batch_mean_over_rows).
Var velocity_moment_matching(Var velocities, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across = {});

/// The batch-mean displacement term (`suhmo train --lambda-offset`, not in the paper): a G that
/// moves every reference by the same offset (all faces drift to one expression or one pan) has
/// a batch-mean displacement from the reference that real motion does not have (for stationary
/// motion E[x_t − x_0] = 0). With d = (X − X_0) P (N, K), X − X_0 the displacements of the
/// graded frames from their references and s_k the data's mean squared displacement along P_k:
///   L = mean_k mu_k^2 / s_k,   mu_k = mean_rows d_k,   dL/dd_nk = 2 mu_k / (s_k N K).
/// Each sample may still go anywhere; only what all of them share costs. `displacements` (N, D),
/// `directions` (D, K), `real_moments` (1, K, all > 0); mu is over every process's rows with `across`.
Var displacement_mean_matching(Var displacements, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across = {});

/// The continuation spread term (`suhmo train --lambda-spread`, not in the paper): a G with a noise
/// input may still continue every start in one way (measured: two samples of one reference stay
/// alike for 10-20 frames, and their head translation is far less varied than real). Two rollouts of
/// the same start with different noise are asked to differ, along each principal direction, at
/// least as much as real frames differ from their window's first frame. With c = (X1 − X2) P
/// (N, K), the differences of the two rollouts' graded frames, m_k = mean_rows c_k^2, s_k the
/// data's mean squared displacement along P_k, e_k = 0.01 s_k:
///   L = mean_k relu(log(s_k + e_k) − log(m_k + e_k))
///   dL/dc_nk = −(1/K) [m_k < s_k] 2 c_nk / (N (m_k + e_k))
/// A one-sided hinge: spread beyond the target costs nothing (real continuations of one start may
/// differ by more). The log keeps the gradient alive where the rollouts are still identical
/// (m_k = 0), where a linear shortfall 1 − m_k / s_k has none. `differences` (N, D), `directions`
/// (D, K), `real_moments` (1, K, all > 0); m is over every process's rows with `across`.
Var continuation_spread_shortfall(Var differences, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across = {});

}  // namespace losses
SUHMO_END
