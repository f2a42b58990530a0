// Discriminator augmentation (DiffAugment, Zhao et al. 2020; ADA, Karras et al. 2020): every
// sequence the discriminators see, real or generated, in the D step and in the G step, first
// goes through the same random family of differentiable transforms, so that D cannot memorise
// the few training sequences and G's gradient flows through the transform.
//
// Per sequence (all its frames alike), with probability p: a similarity about the unit square's
// centre c = (0.5, 0.5),
//   y_t = e^s R(θ) (x_t − c) + c + τ,   s ~ U(±max_log_scale), θ ~ U(±max_angle), τ ~ U(±max_shift)²,
// then optionally per-frame noise y_t += n_t, n_t ~ N(0, noise² I). The two members of a pair
// (rows 2k, 2k+1) share one draw, so what the joint D compares between them is kept. Motion
// statistics are not altered beyond the similarity (no time reversal or speed change: they would
// make real motion unreal). dy/dx = e^s R(θ) (ad::similarity_transform); noise is a constant.
// Shapes: positions are frames of (B, 136), B even.
#pragma once

#include <vector>

#include "autograd/tape.hpp"
#include "data/random.hpp"

SUHMO_BEGIN
namespace losses {

struct DiscriminatorAugment {
  double probability = 0;  ///< per pair of sequences; 0 = off
  double max_angle = 0.1;  ///< radians
  double max_log_scale = 0.1;
  double max_shift = 0.05;  ///< unit-square units
  double noise = 0;         ///< per-frame, per-coordinate standard deviation (0 = none)
};

/// The augmented frames and how many sequences were transformed (for the step's statistics).
struct Augmented {
  std::vector<ad::Var> positions;
  int transformed = 0;
};

/// Which rows of a batch `positions` holds: rows [first, first + its rows) of `batch` (data-parallel
/// training shares a batch's rows out between processes; batch 0 = all of it).
struct BatchRows {
  Index first = 0;
  Index batch = 0;
};

/// Draws one transform per pair of the whole batch from `rng` (the same draws whichever rows are
/// held) and applies the held rows' to every frame of `positions`. `transformed` counts the held
/// rows. With probability 0 it returns the frames unchanged and draws nothing.
Augmented augment_for_discriminators(const std::vector<ad::Var>& positions, const DiscriminatorAugment& options, data::Rng& rng,
                                     BatchRows rows = {});

}  // namespace losses
SUHMO_END
