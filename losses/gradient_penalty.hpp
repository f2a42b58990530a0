// The zero-centred gradient penalty on real data (R1, Mescheder et al. 2018), estimated by a
// finite difference, for every discriminator stream alike.
#pragma once

#include <vector>

#include "autograd/tape.hpp"
#include "data/random.hpp"
#include "losses/scores.hpp"

SUHMO_BEGIN
namespace losses {

/// D's inputs moved by `step` along a random direction: x + step eps, eps ~ N(0, I) drawn from
/// `rng` for every element of every frame's features (constants: the direction gets no gradient).
std::vector<ad::Var> perturbed_inputs(const std::vector<ad::Var>& features, double step, data::Rng& rng);

/// R1 = gamma / 2 E_real ||grad_x D(x)||^2, summed over the frame, marginal and joint streams.
///
/// The engine has no second-order gradients, so the gradient norm is estimated along one random
/// direction per real input: for eps ~ N(0, I), E[(D(x + s eps) - D(x))^2] / s^2 = ||grad_x D(x)||^2
/// (exact for a D that is linear over the step, as a leaky-ReLU MLP is almost everywhere, and
/// O(s^2) off otherwise). Per stream, with c the scores of the real inputs and p the scores of
/// `perturbed_inputs` of them (same windows, shapes (n, 1)):
///   R = gamma / (2 s^2) mean_i (p_i - c_i)^2,   dR/dp_i = gamma (p_i - c_i) / (s^2 n) = -dR/dc_i.
/// Its gradient with respect to D's weights is an ordinary first-order one through both scores.
ad::Var finite_difference_r1(const Scores& clean, const Scores& perturbed, double step, double gamma);

}  // namespace losses
SUHMO_END
