// One post-norm Transformer layer in the arrangement of PyTorch's nn.TransformerEncoderLayer /
// nn.TransformerDecoderLayer (norm_first=False), single-head (nn/attention.hpp):
//   x = LN1(x + SelfAttention(x))
//   x = LN2(x + CrossAttention(x, memory))       (decoder layers only)
//   x = LN3(x + Linear2(ReLU(Linear1(x))))
// Sequences are batch-major, as everywhere in nn/: B sequences of T steps are (B*T, d). The
// memory of a cross-attention is any number of tokens per sequence, (B*M, d): ACTOR's latent
// and reference tokens.
#pragma once

#include <optional>

#include "nn/attention.hpp"
#include "nn/layers.hpp"

SUHMO_BEGIN
namespace nn {

class TransformerLayer : public Module {
 public:
  /// width d, feed-forward width `hidden`; `cross`: a decoder layer with cross-attention.
  TransformerLayer(ParamStore& store, const std::string& name, Index width, Index hidden, bool cross, Rng& rng);

  /// x (B*T, d) -> (B*T, d); `memory` (B*M, d) when the layer has cross-attention, else unused.
  /// With `causal`, step t attends to steps <= t only.
  Var operator()(Var x, Index batch, bool causal, Var memory = Var());

  /// One step of a causal layer without cross-attention (under NoGrad): x (B, d) is this step,
  /// `cache` holds the keys and values of the steps before (and gets this one's).
  Var decode(Var x, KVCache& cache);

  bool has_cross_attention() const { return cross_.has_value(); }

 private:
  Var feed_forward_block(Var x);

  Attention self_;
  std::optional<Attention> cross_;
  LayerNorm norm_self_;
  std::optional<LayerNorm> norm_cross_;
  LayerNorm norm_ff_;
  MLP ff_;
};

}  // namespace nn
SUHMO_END
