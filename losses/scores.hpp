// What the discriminators (models/discriminator.hpp) hand the GAN losses: defined here, below
// models/, so that losses/ does not depend on the models that produce the scores.
#pragma once

#include "autograd/tape.hpp"

SUHMO_BEGIN
namespace losses {

struct Scores {
  ad::Var frame;     ///< (frames*B, 1)
  ad::Var marginal;  ///< (B, 1)
  ad::Var joint;     ///< (B/2, 1), or (B,1) from the second marginal D of the one-sample-D ablation
};

}  // namespace losses
SUHMO_END
