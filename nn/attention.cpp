#include "nn/attention.hpp"

#include <cmath>
#include <vector>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace nn {

void KVCache::reset(Index batch, Index width, Index capacity, Index window) {
  SUHMO_CHECK_SHAPE(window >= 0, "KVCache::reset", "needs window >= 0 (0 = unlimited)");
  batch_ = batch;
  width_ = width;
  length_ = 0;
  capacity_ = 0;
  window_ = window;
  oldest_ = 0;
  grow(std::max<Index>(window > 0 ? std::min(capacity, window) : capacity, 1));
}

void KVCache::grow(Index capacity) {
  Mat k(batch_ * capacity, width_), v(batch_ * capacity, width_);
  for (Index b = 0; b < batch_ && length_ > 0; ++b) {
    k.middleRows(b * capacity, length_) = k_.middleRows(b * capacity_, length_);
    v.middleRows(b * capacity, length_) = v_.middleRows(b * capacity_, length_);
  }
  k_.swap(k);
  v_.swap(v);
  capacity_ = capacity;
}

void KVCache::append(const Eigen::Ref<const Mat>& k, const Eigen::Ref<const Mat>& v) {
  SUHMO_CHECK_SHAPE(k.rows() == batch_ && k.cols() == width_ && v.rows() == batch_ && v.cols() == width_, "KVCache::append",
                  "expects (" + std::to_string(batch_) + "x" + std::to_string(width_) + ") keys and values");
  Index slot = length_;
  if (window_ > 0 && length_ == window_) {
    slot = oldest_;  // full: the new step replaces the oldest
    oldest_ = (oldest_ + 1) % window_;
  } else if (length_ == capacity_) {
    grow(window_ > 0 ? std::min(2 * capacity_, window_) : 2 * capacity_);  // doubling: amortised O(1) per step
  }
  for (Index b = 0; b < batch_; ++b) {
    k_.row(b * capacity_ + slot) = k.row(b);
    v_.row(b * capacity_ + slot) = v.row(b);
  }
  if (slot == length_) ++length_;
}

Attention::Attention(ParamStore& store, const std::string& name, Index width, Rng& rng)
    : Module(store, name), width_(width), out_(store, child("out_proj"), width, width, rng) {
  in_w_ = add_param("in_proj_weight", 3 * width, width);
  in_b_ = add_param("in_proj_bias", 1, 3 * width);
  // As nn.MultiheadAttention: xavier_uniform on in_proj (fan_in d, fan_out 3d), zero biases.
  fill_uniform(in_w_.value(), std::sqrt(Real(6) / static_cast<Real>(4 * width)), rng);
  out_.bias().value().setZero();
}

Var Attention::project(Var x, int which) {
  Var w = ad::slice_rows(in_w_.var(), which * width_, width_);
  Var b = ad::slice_cols(in_b_.var(), which * width_, width_);
  return ad::add_rowvec(ad::matmul_nt(x, w), b);
}

Var Attention::operator()(Var queries_from, Var keys_from, Index batch, bool causal) {
  Var q = project(queries_from, 0), k = project(keys_from, 1), v = project(keys_from, 2);
  return attend_projected(q, k, v, batch, causal);
}

Var Attention::attend_projected(Var q, Var k, Var v, Index batch, bool causal) {
  return out_(ad::attention(q, k, v, batch, causal));
}

Var Attention::decode(Var x_q, Var x_kv, KVCache& cache) {
  SUHMO_CHECK_SHAPE(!ad::tape().grad_enabled(), "Attention::decode", "is for generation: call it under NoGrad");
  const Index B = x_q.rows();
  if (cache.length() == 0 && cache.batch() != B) cache.reset(B, width_, 64, cache.window());
  Var q = project(x_q, 0), k = project(x_kv, 1), v = project(x_kv, 2);
  cache.append(k.val(), v.val());
  MatMap out = ad::tape().new_value(B, width_);
  const Real inv_sqrt_d = Real(1) / std::sqrt(static_cast<Real>(width_));
  Real* scores_mem = ad::tape().scratch(cache.length());
  for (Index b = 0; b < B; ++b) {
    Eigen::Map<Eigen::Matrix<Real, Eigen::Dynamic, 1>> s(scores_mem, cache.length());
    s.noalias() = inv_sqrt_d * (cache.keys(b) * q.val().row(b).transpose());
    s = (s.array() - s.maxCoeff()).exp();
    s /= s.sum();
    out.row(b).noalias() = s.transpose() * cache.values(b);
  }
  return out_(ad::tape().constant(out));
}

Var pair_swap_sequences(Var x, Index batch) {
  SUHMO_CHECK_SHAPE(batch % 2 == 0 && x.rows() % batch == 0, "pair_swap_sequences",
                  ad::shape_str(x) + " does not hold an even batch of " + std::to_string(batch) + " sequences");
  const Index T = x.rows() / batch;
  Index* index = ad::tape().scratch_array<Index>(static_cast<std::size_t>(x.rows()));
  for (Index b = 0; b < batch; ++b)
    for (Index t = 0; t < T; ++t) index[b * T + t] = (b ^ 1) * T + t;
  return ad::gather_rows(x, index, x.rows());
}

Mat sinusoidal_encoding(Index steps, Index width, Real base, Real scale) {
  Mat pe(steps, width);
  for (Index p = 0; p < steps; ++p)
    for (Index i = 0; i < width; ++i) {
      Real angle = static_cast<Real>(p) / std::pow(base, static_cast<Real>(2 * (i / 2)) / static_cast<Real>(width));
      pe(p, i) = scale * (i % 2 == 0 ? std::sin(angle) : std::cos(angle));
    }
  return pe;
}

}  // namespace nn
SUHMO_END
