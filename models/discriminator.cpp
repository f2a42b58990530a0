#include "models/discriminator.hpp"

#include <algorithm>

#include "autograd/ops.hpp"
#include "data/random.hpp"

SUHMO_BEGIN
namespace models {

std::vector<Var> sequence_features(const std::vector<Var>& x) {
  ad::check_shape(x.size() >= 3, "sequence_features", "needs two history frames and at least one frame");
  std::vector<Var> features;
  Var v_prev = ad::sub(x[1], x[0]);
  for (std::size_t t = 2; t < x.size(); ++t) {
    Var v = ad::sub(x[t], x[t - 1]);
    features.push_back(ad::concat_cols({x[t], v, ad::sub(v, v_prev)}));
    v_prev = v;
  }
  return features;
}

namespace {
int uniform_int(nn::Rng& rng, int lo, int hi) {  // inclusive
  return lo + static_cast<int>(data::uniform_index(rng, static_cast<std::uint64_t>(hi - lo + 1)));
}
}  // namespace

std::vector<Window> draw_windows(const ModelConfig& c, int length, nn::Rng& rng) {
  std::vector<Window> w;
  switch (c.windows) {
    case WindowMode::Full:
      w.push_back({0, length, Real(1)});
      break;
    case WindowMode::Random:
      for (int i = 0; i < c.windows_per_step; ++i) {
        int tau = uniform_int(rng, std::min(c.min_window, length), length);
        const int start = c.start_window && i == 0 ? 0 : uniform_int(rng, 0, length - tau);
        w.push_back({start, tau, Real(1) / static_cast<Real>(c.windows_per_step)});
      }
      break;
    case WindowMode::Grid: {
      // The authors' grid: every window of each scale, stride tau/2, equal weight per scale.
      std::vector<int> scales;
      for (int tau : {5, 10, 20, 40})
        if (tau <= length) scales.push_back(tau);
      if (scales.empty()) scales.push_back(length);
      for (int tau : scales) {
        int stride = std::max(1, tau / 2);
        std::vector<int> starts;
        for (int t = 0; t + tau <= length; t += stride) starts.push_back(t);
        for (int t : starts)
          w.push_back({t, tau, Real(1) / static_cast<Real>(scales.size() * starts.size())});
      }
      break;
    }
  }
  return w;
}

Var SequenceDiscriminator::score(const std::vector<Var>& features, const Window& w) {
  ad::check_shape(w.start >= 0 && w.length >= 1 && w.start + w.length <= static_cast<int>(features.size()),
                  "SequenceDiscriminator", "window outside the sequence");
  std::vector<Var> frames(features.begin() + w.start, features.begin() + w.start + w.length);
  Var time_major = ad::concat_rows(frames);  // (tau*B, 408), row t*B + b
  return score_time_major(time_major, w.length, features[0].rows());
}

LstmSequenceDiscriminator::LstmSequenceDiscriminator(ad::ParamStore& store, const std::string& name, const ModelConfig& c,
                                                     bool joint, nn::Rng& rng)
    : SequenceDiscriminator(store, name, joint),
      lstm_(store, child("lstm"), kFeatureDim, c.hidden, rng),
      head_(store, child("head"), std::vector<Index>{c.hidden, c.hidden, 1}, rng,
            nn::MLPOptions{false, Real(0.2), nn::Init::TorchDefault, c.spectral_norm_d}) {}

Var LstmSequenceDiscriminator::score_time_major(Var x, Index steps, Index batch) {
  Var h = nn::lstm_hidden(lstm_.run(x, steps, lstm_.zero_state(batch)));
  return head_(joint_ ? ad::pair_reduce(h) : h);  // joint: batch-pool of the pair's encodings
}

TransformerSequenceDiscriminator::TransformerSequenceDiscriminator(ad::ParamStore& store, const std::string& name,
                                                                   const ModelConfig& c, bool joint, nn::Rng& rng)
    : SequenceDiscriminator(store, name, joint),
      embed_dim_(c.embed_d),
      positional_encoding_(c.positional_encoding_d),
      embed_(store, child("embed"), kFeatureDim, c.embed_d, rng),
      attention_(store, child("attention"), c.embed_d, rng),
      ln_att_(store, child("ln_attention"), c.embed_d),
      ln_ff_(store, child("ln_ff"), c.embed_d),
      ff_(store, child("ff"), std::vector<Index>{c.embed_d, c.hidden, c.embed_d}, rng,
          nn::MLPOptions{false, Real(0.2), nn::Init::TorchDefault, false}),
      class_token_(new_class_token(c.embed_d, rng)),
      head_(store, child("head"), std::vector<Index>{c.embed_d, c.hidden, 1}, rng,
            nn::MLPOptions{true, Real(0.2), nn::Init::TorchDefault, false}) {}

ad::Parameter TransformerSequenceDiscriminator::new_class_token(Index width, nn::Rng& rng) {
  ad::Parameter token = add_param("class_token", 1, width);
  nn::fill_normal(token.value(), Real(0.1), rng);
  return token;
}

Var TransformerSequenceDiscriminator::score_time_major(Var x, Index steps, Index batch) {
  const Index T = steps + 1;  // class token first
  Var e = embed_(x);          // (steps*B, E) time-major
  // Batch-major with the class token in front: row b*T + 0 is the token, b*T + 1 + t frame t.
  Var with_token = ad::concat_rows({e, class_token_.var()});
  Index* index = ad::tape().scratch_array<Index>(static_cast<std::size_t>(batch * T));
  for (Index b = 0; b < batch; ++b) {
    index[b * T] = steps * batch;
    for (Index t = 0; t < steps; ++t) index[b * T + 1 + t] = t * batch + b;
  }
  Var z = ad::gather_rows(with_token, index, batch * T);
  if (positional_encoding_) {
    Mat pe = nn::sinusoidal_encoding(T, embed_dim_, Real(1000), Real(0.02)).replicate(batch, 1);
    z = ad::add(z, ad::tape().constant(pe));
  }
  Var s = ln_att_(ad::add(z, attention_(z, z, batch, /*causal=*/false)));
  Index groups = batch;
  if (joint_) {
    // Late pool (paper Fig. 2): max over the pair, step by step, after self-attention.
    Index* interleave = ad::tape().scratch_array<Index>(static_cast<std::size_t>(batch * T));
    for (Index k = 0; k < batch / 2; ++k)
      for (Index t = 0; t < T; ++t)
        for (Index m = 0; m < 2; ++m) interleave[(k * T + t) * 2 + m] = (2 * k + m) * T + t;
    s = ad::pair_reduce(ad::gather_rows(s, interleave, batch * T));  // (B/2*T, E)
    groups = batch / 2;
  }
  Var y = ln_ff_(ad::add(s, ff_(s)));
  Index* tokens = ad::tape().scratch_array<Index>(static_cast<std::size_t>(groups));
  for (Index g = 0; g < groups; ++g) tokens[g] = g * T;
  return head_(ad::gather_rows(y, tokens, groups));
}

std::unique_ptr<SequenceDiscriminator> make_sequence_discriminator(ad::ParamStore& store, const std::string& name,
                                                                   const ModelConfig& c, bool joint, nn::Rng& rng) {
  if (c.discriminator_variant() == Variant::Rnn) return std::make_unique<LstmSequenceDiscriminator>(store, name, c, joint, rng);
  return std::make_unique<TransformerSequenceDiscriminator>(store, name, c, joint, rng);
}

Discriminators::Discriminators(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      frame_(store_, "frame", {kFeatureDim, c.hidden, c.hidden, 1}, rng, {false, Real(0.2), nn::Init::KaimingNormal, c.spectral_norm_d}),
      marginal_(make_sequence_discriminator(store_, "marginal", c, false, rng)),
      joint_(make_sequence_discriminator(store_, c.joint_d ? "joint" : "marginal2", c, c.joint_d, rng)) {
  auto nonzero = [](double s) { return static_cast<Real>(s > 0 ? s : 1.0); };
  input_scale_ = Mat::Ones(1, kFeatureDim);
  input_scale_.middleCols(kFrameDim, kFrameDim).setConstant(nonzero(c.velocity_scale));
  input_scale_.middleCols(2 * kFrameDim, kFrameDim).setConstant(nonzero(c.acceleration_scale));
}

Var Discriminators::scaled(Var f) const { return ad::mul_rowvec(f, ad::tape().constant(input_scale_)); }

Scores Discriminators::score(const std::vector<Var>& unscaled, int first_generated, const std::vector<Window>& windows) {
  Scores s;
  std::vector<Var> features;
  for (const Var& f : unscaled) features.push_back(scaled(f));
  std::vector<Var> generated(features.begin() + first_generated, features.end());
  s.frame = frame_(ad::concat_rows(generated));
  for (const Window& w : windows) {
    Var m = ad::scale(marginal_->score(features, w), w.weight);
    Var j = ad::scale(joint_->score(features, w), w.weight);
    s.marginal = s.marginal.defined() ? ad::add(s.marginal, m) : m;
    s.joint = s.joint.defined() ? ad::add(s.joint, j) : j;
  }
  return s;
}

}  // namespace models
SUHMO_END
