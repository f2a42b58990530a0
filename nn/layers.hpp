// Small layers: LayerNorm (gain and bias), LeakyReLU, and the MLP built from them.
#pragma once

#include <vector>

#include "nn/linear.hpp"

SUHMO_BEGIN
namespace nn {

class LayerNorm : public Module {
 public:
  /// PyTorch's nn.LayerNorm(width): gain 1, bias 0, eps 1e-5.
  LayerNorm(ParamStore& store, const std::string& name, Index width, Real eps = Real(1e-5));
  Var operator()(Var x);
  Parameter gain() const { return gain_; }
  Parameter bias() const { return bias_; }

 private:
  Parameter gain_, bias_;
  Real eps_;
};

struct LeakyReLU {
  Real slope = Real(0.01);
  Var operator()(Var x) const;
};

struct MLPOptions {
  bool layer_norm = false;  ///< LayerNorm after every hidden Linear (order: linear, norm, activation)
  Real slope = Real(0.01);  ///< LeakyReLU slope
  Init init = Init::TorchDefault;
  bool spectral_norm = false;
};

/// widths = {in, hidden..., out}: Linear -> [LayerNorm] -> LeakyReLU for every hidden layer, then a
/// last Linear with no activation. Parameters are named "<name>.<i>.weight" like nn.Sequential
/// ("<name>.<i>" for the Linear at position i, "<name>.<i+1>" for its LayerNorm).
class MLP : public Module {
 public:
  MLP(ParamStore& store, const std::string& name, const std::vector<Index>& widths, Rng& rng, MLPOptions options = {});
  Var operator()(Var x);
  std::vector<Linear>& linears() { return linears_; }

 private:
  std::vector<Linear> linears_;
  std::vector<LayerNorm> norms_;
  LeakyReLU act_;
};

}  // namespace nn
SUHMO_END
