// SUHMo's loss (paper eq. 6): the hinge losses of the three discriminators plus lambda times an
// L2 term to the real continuation.
//   D: sum_s mean relu(1 - D_s(real)) + mean relu(1 + D_s(fake))
//   G: sum_s -mean D_s(fake) + lambda L2
#pragma once

#include <vector>

#include "autograd/tape.hpp"
#include "losses/scores.hpp"

SUHMO_BEGIN
namespace losses {

using ad::Var;

/// Sum over the frame, marginal and joint streams of the hinge D loss.
Var discriminator_hinge(const Scores& real, const Scores& fake);
/// Sum over the three streams of -mean D(fake).
Var generator_adversarial(const Scores& fake);
/// The authors' l2_loss: mean over frames and landmarks of the squared Euclidean distance
/// between generated and real [pos, vel, acc] (= 2 x the element-wise MSE, since each landmark
/// has an x and a y). `fake` and `real` are lists of per-frame features (B, 408).
Var feature_l2(const std::vector<Var>& fake, const std::vector<Var>& real);

}  // namespace losses
SUHMO_END
