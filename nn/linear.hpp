// Linear layer y = x W^T + b, with PyTorch's layout (weight (out,in), bias (1,out)) and default
// initialisation, Kaiming-normal as an option, and optional spectral normalisation of W.
#pragma once

#include "nn/module.hpp"

SUHMO_BEGIN
namespace nn {

enum class Init { TorchDefault, KaimingNormal };

struct LinearOptions {
  bool bias = true;
  Init init = Init::TorchDefault;
  bool spectral_norm = false;  ///< W / sigma(W), sigma by one power iteration per training forward
};

class Linear : public Module {
 public:
  Linear(ParamStore& store, const std::string& name, Index in, Index out, Rng& rng, LinearOptions options = {});

  /// x (N,in) -> (N,out).
  Var operator()(Var x);
  /// leaky_relu(this(x), slope) as one node when the layer has a bias and slope >= 0
  /// (ad::linear_leaky_relu: no pre-activation kept), else as the two ops.
  Var with_leaky_relu(Var x, Real slope);

  /// The weight actually applied (spectrally normalised when enabled).
  Var effective_weight();

  Index in_features() const { return in_; }
  Index out_features() const { return out_; }
  Parameter weight() const { return weight_; }
  Parameter bias() const { return bias_; }
  bool spectral_norm() const { return options_.spectral_norm; }
  /// The power-iteration vector u (1,out). Like PyTorch's `weight_u` buffer it is state, not a
  /// trained parameter: it lives in the store (so checkpoints carry it) but never gets a gradient,
  /// so Adam leaves it unchanged.
  MatMap spectral_u() { return u_.value(); }

 private:
  Index in_, out_;
  LinearOptions options_;
  Parameter weight_, bias_;
  Parameter u_;  // only with spectral norm
};

/// y = W / sigma with sigma = u^T W v, where u, v come from one power iteration (treated as
/// constants, as PyTorch's spectral_norm does).  dW += dy / sigma - <dy, W> / sigma^2 u v^T.
/// W (out,in), u (1,out), v (1,in) -> (out,in).  `u` and `v` must outlive the backward pass.
Var spectral_normalize(Var w, const Real* u, const Real* v);

}  // namespace nn
SUHMO_END
