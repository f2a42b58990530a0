// Single-head scaled dot-product attention with nn.MultiheadAttention(d, 1)'s parameter layout
// (in_proj_weight (3d,d) = [W_q; W_k; W_v], in_proj_bias (1,3d), out_proj.{weight,bias}), so
// weights exchange with PyTorch.
//
// Sequences are stored batch-major: B sequences of T steps are a (B*T, d) matrix whose rows
// b*T .. b*T+T-1 are sequence b. Self-attention takes keys from the queries' own sequence;
// batch-cross attention (SUHMo) takes them from the partner's (see pair_swap_sequences).
// For step-by-step decoding, a KVCache keeps the keys and values of past steps so a new step
// costs O(t) and gives exactly what recomputing the whole prefix would.
#pragma once

#include "nn/linear.hpp"

SUHMO_BEGIN
namespace nn {

/// Keys and values of past steps for `batch` sequences (no gradients: generation only).
///
/// With a `window` W > 0 the cache keeps only the last W steps: once full, a new step overwrites
/// the oldest slot, so a step costs O(W) however long the sequence. Attention without positional
/// encoding is a function of the *set* of keys, so the slots' order does not matter to decode();
/// slot(s) gives the chronological order for callers that need it.
class KVCache {
 public:
  void reset(Index batch, Index width, Index capacity = 64, Index window = 0);
  /// Steps held: min(steps appended, window).
  Index length() const { return length_; }
  Index batch() const { return batch_; }
  Index window() const { return window_; }
  /// Appends one step: k, v (B, width).
  void append(const Eigen::Ref<const Mat>& k, const Eigen::Ref<const Mat>& v);
  /// Keys / values of sequence b: (length, width), slots in storage order.
  ConstMatMap keys(Index b) const { return ConstMatMap(k_.data() + b * capacity_ * width_, length_, width_); }
  ConstMatMap values(Index b) const { return ConstMatMap(v_.data() + b * capacity_ * width_, length_, width_); }
  /// The storage slot of the s-th oldest step held (0 <= s < length()).
  Index slot(Index s) const { return (oldest_ + s) % length_; }

 private:
  void grow(Index capacity);
  Index batch_ = 0, width_ = 0, capacity_ = 0, length_ = 0, window_ = 0;
  Index oldest_ = 0;  // slot of the oldest step once the window is full (0 before)
  Mat k_, v_;  // (batch * capacity, width), sequence b at rows [b*capacity, b*capacity + length)
};

class Attention : public Module {
 public:
  Attention(ParamStore& store, const std::string& name, Index width, Rng& rng);

  /// queries_from (B*Tq, d), keys_from (B*Tk, d) -> (B*Tq, d). With `causal`, query t attends
  /// to keys j <= t + Tk - Tq.
  Var operator()(Var queries_from, Var keys_from, Index batch, bool causal);

  /// One decoding step (under NoGrad): x_q, x_kv (B, d) are this step's query and key/value
  /// sources; their keys/values are appended to `cache`, and the step attends to all of it.
  Var decode(Var x_q, Var x_kv, KVCache& cache);

  /// The projections (x W^T + b) and the attention of projected queries/keys/values followed by
  /// the output projection: for decoders that keep projected keys of past steps themselves.
  Var query(Var x) { return project(x, 0); }
  Var key(Var x) { return project(x, 1); }
  Var value(Var x) { return project(x, 2); }
  Var attend_projected(Var q, Var k, Var v, Index batch, bool causal);

  Index width() const { return width_; }
  Parameter in_proj_weight() const { return in_w_; }
  Parameter in_proj_bias() const { return in_b_; }
  Linear& out_proj() { return out_; }

 private:
  Var project(Var x, int which);  // which: 0 = query, 1 = key, 2 = value
  Index width_;
  Parameter in_w_, in_b_;
  Linear out_;
};

/// Rows of sequence 2k and 2k+1 swapped: (B*T, d) batch-major -> the partner's sequence.
Var pair_swap_sequences(Var x, Index batch);

/// Sinusoidal positional encoding (Vaswani et al.): PE[p, 2i] = sin(p / base^(2i/d)),
/// PE[p, 2i+1] = cos(...), times `scale`.  (steps, d).
Mat sinusoidal_encoding(Index steps, Index width, Real base = Real(10000), Real scale = Real(1));

}  // namespace nn
SUHMO_END
