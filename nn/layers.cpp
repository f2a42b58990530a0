#include "nn/layers.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace nn {

LayerNorm::LayerNorm(ParamStore& store, const std::string& name, Index width, Real eps)
    : Module(store, name), eps_(eps) {
  gain_ = add_param("weight", 1, width);
  bias_ = add_param("bias", 1, width);
  gain_.value().setOnes();
}

Var LayerNorm::operator()(Var x) { return ad::layer_norm(x, gain_.var(), bias_.var(), eps_); }

Var LeakyReLU::operator()(Var x) const { return ad::leaky_relu(x, slope); }

MLP::MLP(ParamStore& store, const std::string& name, const std::vector<Index>& widths, Rng& rng, MLPOptions options)
    : Module(store, name), act_{options.slope} {
  SUHMO_CHECK_SHAPE(widths.size() >= 2, "MLP", name + " needs at least input and output widths");
  LinearOptions lin{true, options.init, options.spectral_norm};
  // nn.Sequential numbering: Linear, [LayerNorm], LeakyReLU per hidden layer, then the last Linear.
  int position = 0;
  for (std::size_t i = 0; i + 1 < widths.size(); ++i) {
    linears_.emplace_back(store, child(std::to_string(position)), widths[i], widths[i + 1], rng, lin);
    ++position;
    if (i + 2 < widths.size()) {
      if (options.layer_norm) norms_.emplace_back(store, child(std::to_string(position++)), widths[i + 1]);
      ++position;  // the activation
    }
  }
}

Var MLP::operator()(Var x) {
  for (std::size_t i = 0; i < linears_.size(); ++i) {
    const bool hidden = i + 1 < linears_.size();
    if (hidden && norms_.empty()) {
      x = linears_[i].with_leaky_relu(x, act_.slope);
      continue;
    }
    x = linears_[i](x);
    if (hidden) {
      x = norms_[i](x);
      x = act_(x);
    }
  }
  return x;
}

}  // namespace nn
SUHMO_END
