#include "nn/transformer_layer.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace nn {

TransformerLayer::TransformerLayer(ParamStore& store, const std::string& name, Index width, Index hidden, bool cross, Rng& rng)
    : Module(store, name),
      self_(store, child("self_attn"), width, rng),
      cross_(cross ? std::optional<Attention>(std::in_place, store, child("cross_attn"), width, rng) : std::nullopt),
      norm_self_(store, child("norm_self"), width),
      norm_cross_(cross ? std::optional<LayerNorm>(std::in_place, store, child("norm_cross"), width) : std::nullopt),
      norm_ff_(store, child("norm_ff"), width),
      // ReLU (slope 0), as PyTorch's default activation.
      ff_(store, child("ff"), {width, hidden, width}, rng, {false, Real(0), Init::TorchDefault, false}) {}

Var TransformerLayer::feed_forward_block(Var x) { return norm_ff_(ad::add(x, ff_(x))); }

Var TransformerLayer::operator()(Var x, Index batch, bool causal, Var memory) {
  SUHMO_CHECK_SHAPE(cross_.has_value() == memory.defined(), "TransformerLayer",
                    name() + (cross_ ? ": a decoder layer needs a memory" : ": a layer without cross-attention takes no memory"));
  x = norm_self_(ad::add(x, self_(x, x, batch, causal)));
  if (cross_) x = (*norm_cross_)(ad::add(x, (*cross_)(x, memory, batch, false)));
  return feed_forward_block(x);
}

Var TransformerLayer::decode(Var x, KVCache& cache) {
  SUHMO_CHECK_SHAPE(!cross_, "TransformerLayer::decode", name() + ": step-wise decoding is for layers without cross-attention");
  x = norm_self_(ad::add(x, self_.decode(x, x, cache)));
  return feed_forward_block(x);
}

}  // namespace nn
SUHMO_END
