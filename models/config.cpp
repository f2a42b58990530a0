#include "models/config.hpp"

#include <map>
#include <sstream>
#include <stdexcept>

SUHMO_BEGIN
namespace models {

const char* to_string(Variant v) { return v == Variant::Rnn ? "rnn" : "transformer"; }

const char* to_string(WindowMode w) {
  switch (w) {
    case WindowMode::Random: return "random";
    case WindowMode::Grid: return "grid";
    case WindowMode::Full: return "full";
  }
  return "?";
}

Variant parse_variant(const std::string& s) {
  if (s == "rnn") return Variant::Rnn;
  if (s == "transformer") return Variant::Transformer;
  throw std::invalid_argument("variant must be 'rnn' or 'transformer', got '" + s + "'");
}

WindowMode parse_window_mode(const std::string& s) {
  if (s == "random") return WindowMode::Random;
  if (s == "grid") return WindowMode::Grid;
  if (s == "full") return WindowMode::Full;
  throw std::invalid_argument("windows must be 'random', 'grid' or 'full', got '" + s + "'");
}

std::string ModelConfig::to_text() const {
  std::ostringstream o;
  o.precision(17);
  o << "variant=" << to_string(variant) << "\nd_variant=" << (d_variant ? to_string(*d_variant) : "same") << "\nhidden=" << hidden << "\nembed=" << embed << "\nembed_d=" << embed_d << "\nattention_window=" << attention_window
    << "\npred_len=" << pred_len << "\nmax_observed=" << max_observed << "\nlearned_init=" << learned_init
    << "\npair_g=" << pair_g << "\njoint_d=" << joint_d << "\ndelta=" << delta << "\nadversarial=" << adversarial
    << "\nspectral_norm_d=" << spectral_norm_d << "\nspectral_norm_g=" << spectral_norm_g << "\npositional_encoding_d=" << positional_encoding_d
    << "\nanchor_input=" << anchor_input << "\nhead_skip=" << head_skip << "\nmean_reversion=" << mean_reversion << "\nvelocity_modes=" << velocity_modes
    << "\nvelocity_scale=" << velocity_scale << "\nacceleration_scale=" << acceleration_scale
    << "\nwindows=" << to_string(windows) << "\nwindows_per_step=" << windows_per_step << "\nmin_window=" << min_window
    << "\n";
  return o.str();
}

ModelConfig ModelConfig::parse(const std::string& text) {
  std::map<std::string, std::string> kv;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto eq = line.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("model config: line without '=': " + line);
    kv[line.substr(0, eq)] = line.substr(eq + 1);
  }
  ModelConfig c;
  auto take = [&](const char* key) -> std::string {
    auto it = kv.find(key);
    if (it == kv.end()) throw std::invalid_argument(std::string("model config: missing key '") + key + "'");
    std::string v = it->second;
    kv.erase(it);
    return v;
  };
  auto to_int = [](const std::string& key, const std::string& v) {
    try {
      std::size_t used = 0;
      int x = std::stoi(v, &used);
      if (used != v.size()) throw std::invalid_argument("");
      return x;
    } catch (const std::exception&) {
      throw std::invalid_argument("model config: '" + key + "' is not an integer: '" + v + "'");
    }
  };
  auto to_bool = [&](const char* key) { return to_int(key, take(key)) != 0; };
  auto to_double = [&](const char* key) {
    std::string v = take(key);
    try {
      std::size_t used = 0;
      double x = std::stod(v, &used);
      if (used != v.size()) throw std::invalid_argument("");
      return x;
    } catch (const std::exception&) {
      throw std::invalid_argument(std::string("model config: '") + key + "' is not a number: '" + v + "'");
    }
  };
  c.variant = parse_variant(take("variant"));
  if (kv.count("d_variant")) {  // written since 2026-12-15
    const std::string d = take("d_variant");
    if (d != "same") c.d_variant = parse_variant(d);
  }
  c.hidden = to_int("hidden", take("hidden"));
  c.embed = to_int("embed", take("embed"));
  c.embed_d = to_int("embed_d", take("embed_d"));
  // Written since 2026-12-15; configurations from before had no window (0).
  c.attention_window = kv.count("attention_window") ? to_int("attention_window", take("attention_window")) : 0;
  c.pred_len = to_int("pred_len", take("pred_len"));
  c.max_observed = to_int("max_observed", take("max_observed"));
  c.learned_init = to_bool("learned_init");
  c.pair_g = to_bool("pair_g");
  c.joint_d = to_bool("joint_d");
  c.delta = to_bool("delta");
  c.adversarial = to_bool("adversarial");
  c.spectral_norm_d = to_bool("spectral_norm_d");
  c.spectral_norm_g = to_bool("spectral_norm_g");
  c.positional_encoding_d = to_bool("positional_encoding_d");
  c.anchor_input = kv.count("anchor_input") ? to_bool("anchor_input") : false;  // since 2026-12-15
  c.head_skip = kv.count("head_skip") ? to_bool("head_skip") : false;            // since 2026-12-15
  c.mean_reversion = kv.count("mean_reversion") ? to_double("mean_reversion") : 0.0;  // since 2026-12-15
  c.velocity_modes = kv.count("velocity_modes") ? to_int("velocity_modes", take("velocity_modes")) : 0;  // since 2026-12-15
  c.velocity_scale = to_double("velocity_scale");
  c.acceleration_scale = to_double("acceleration_scale");
  c.windows = parse_window_mode(take("windows"));
  c.windows_per_step = to_int("windows_per_step", take("windows_per_step"));
  c.min_window = to_int("min_window", take("min_window"));
  if (!kv.empty()) throw std::invalid_argument("model config: unknown key '" + kv.begin()->first + "'");
  c.validate();
  return c;
}

void ModelConfig::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
  };
  require(hidden >= 2 && hidden <= 8192, "hidden must be in [2, 8192], got " + std::to_string(hidden));
  require(embed >= 2 && embed <= 8192, "embed must be in [2, 8192], got " + std::to_string(embed));
  require(velocity_modes >= 0 && velocity_modes <= 136, "velocity-modes must be in [0, 136], got " + std::to_string(velocity_modes));
  require(!(delta && velocity_modes > 0), "velocity modes are defined for the velocity generator, not the delta baseline");
  require(mean_reversion >= 0 && mean_reversion < 1, "mean-reversion must be in [0, 1), got " + std::to_string(mean_reversion));
  require(!(delta && mean_reversion > 0), "mean reversion is defined for the velocity generator, not the delta baseline");
  require(attention_window >= 0 && attention_window <= 100000,
          "attention-window must be in [0, 100000] (0 = unlimited), got " + std::to_string(attention_window));
  require(embed_d >= 2 && embed_d <= 8192, "embed-d must be in [2, 8192], got " + std::to_string(embed_d));
  require(pred_len >= 2 && pred_len <= 1000, "pred-len must be in [2, 1000], got " + std::to_string(pred_len));
  require(max_observed >= 1 && max_observed <= 50, "max-observed must be in [1, 50], got " + std::to_string(max_observed));
  require(windows_per_step >= 1 && windows_per_step <= 64, "windows-per-step must be in [1, 64]");
  require(min_window >= 2 && min_window <= pred_len, "min-window must be in [2, pred-len], got " + std::to_string(min_window));
  require(velocity_scale >= 0 && velocity_scale < 1e6 && acceleration_scale >= 0 && acceleration_scale < 1e6,
          "feature scales must be in [0, 1e6)");
  require(!(delta && variant == Variant::Transformer), "the delta-based baseline is defined for the rnn variant only");
}

}  // namespace models
SUHMO_END
