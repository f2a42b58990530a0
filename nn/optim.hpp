// Optimisation over one ParamStore: Adam (PyTorch semantics), a step learning-rate schedule and
// global-norm gradient clipping.
//
// A store keeps values, gradients and Adam's two moments as four flat arrays of equal length
// (autograd/params.hpp), so every function here is one loop over memory, like llm.c's
// gpt2_update. Adam's own state is only the step counter; the moments live in the store, which
// is what lets a checkpoint save and restore the optimiser with the parameters (nn/checkpoint.hpp).
//
// PyTorch references (torch 1.13): torch.optim.Adam (single-tensor path, amsgrad=False,
// weight_decay=0), torch.optim.lr_scheduler.StepLR, torch.nn.utils.clip_grad_norm_.
#pragma once

#include <cstdint>

#include "autograd/params.hpp"

SUHMO_BEGIN
namespace nn {

struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;  ///< SUHMo trains with (0.5, 0.999)
  double beta2 = 0.999;
  double eps = 1e-8;   ///< added to sqrt(v_hat), not to v_hat (PyTorch)
};

/// Adam without weight decay, bias-corrected, exactly as torch.optim.Adam computes it:
///   t += 1;  m = b1 m + (1-b1) g;  v = b2 v + (1-b2) g^2
///   p -= (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
class Adam {
 public:
  explicit Adam(ad::ParamStore& store, const AdamOptions& options = {});

  /// One update of every parameter from the gradients currently in the store.
  /// Throws std::logic_error when the store's size changed after construction, or when an
  /// ad::ConstantOperandScope still declares its values constant.
  void step();

  double lr() const { return options_.lr; }
  void set_lr(double lr) { options_.lr = lr; }
  const AdamOptions& options() const { return options_; }

  /// Number of steps taken (PyTorch's state['step']); drives the bias correction.
  std::int64_t step_count() const { return step_; }
  /// For checkpoint restore: the moments come back through the store, the count through here.
  void set_step_count(std::int64_t t);
  /// Forget the optimiser state: step count 0 and both moments zeroed in the store.
  void reset();

  ad::ParamStore& store() const { return *store_; }

 private:
  ad::ParamStore* store_;
  AdamOptions options_;
  std::int64_t step_ = 0;
  std::size_t size_;  // store size at construction: adding parameters later is a bug
};

/// torch.optim.lr_scheduler.StepLR as a pure function of the iteration:
/// lr(it) = base_lr * gamma^floor(it / step_size).
class StepLR {
 public:
  StepLR(double base_lr, std::int64_t step_size, double gamma);
  double lr_at(std::int64_t iteration) const;
  /// Sets the optimiser's learning rate for `iteration`.
  void apply(Adam& adam, std::int64_t iteration) const { adam.set_lr(lr_at(iteration)); }

 private:
  double base_lr_;
  std::int64_t step_size_;
  double gamma_;
};

/// sqrt of the sum of squares of every gradient in the store, accumulated in double over
/// fixed-size chunks so the result does not depend on the number of OpenMP threads.
double global_grad_norm(const ad::ParamStore& store);

/// torch.nn.utils.clip_grad_norm_ (norm_type 2): scales all gradients by
/// max_norm / (norm + 1e-6) when that factor is below 1, and returns the norm before clipping.
/// A non-finite norm is returned as is and the gradients are left alone (PyTorch would turn
/// them into NaN); callers should skip the step then.
double clip_grad_norm(ad::ParamStore& store, double max_norm);

}  // namespace nn
SUHMO_END
