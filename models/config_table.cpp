#include "models/config_table.hpp"

SUHMO_BEGIN
namespace models {

std::string Range::text() const {
  auto bound = [](double v) {
    if (std::isinf(v)) return std::string(v < 0 ? "-inf" : "inf");
    return setting_codec::format(v);
  };
  return std::string(lo_open ? "(" : "[") + bound(lo) + ", " + bound(hi) + (hi_open ? ")" : "]");
}

namespace setting_codec {
std::string enum_choices(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + ("'" + names[i] + "'");
  return s;
}
}  // namespace setting_codec

ConfigText split_config_text(const std::string& text, const std::string& what) {
  ConfigText kv;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    if (line.empty()) continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument(what + ": not a key=value line: '" + line + "'");
    if (!kv.emplace(line.substr(0, eq), line.substr(eq + 1)).second)
      throw std::invalid_argument(what + ": key '" + line.substr(0, eq) + "' given twice");
  }
  return kv;
}

void migrate_config_text(ConfigText& kv, ConfigKind kind, const std::string& what) {
  int version = 1;  // texts written before the version key existed
  if (auto it = kv.find(kConfigVersionKey); it != kv.end()) {
    try {
      version = setting_codec::parse<int>(it->second);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(what + ": " + kConfigVersionKey + " " + e.what());
    }
    if (version < 1 || version > kConfigVersion)
      throw std::invalid_argument(what + ": " + kConfigVersionKey + " " + it->second + " is not one this suhmo reads (1.." +
                                  std::to_string(kConfigVersion) + "; written by a newer suhmo?)");
  }
  if (version < 2) {
    // Version 1 texts omit the settings added while version 1 was written; each value below is
    // what the code did before the setting existed.
    const std::vector<std::pair<const char*, const char*>> added =
        kind == ConfigKind::Model
            ? std::vector<std::pair<const char*, const char*>>{{"d_variant", "same"},   {"attention_window", "0"},
                                                               {"anchor_input", "0"},   {"head_skip", "0"},
                                                               {"mean_reversion", "0"}, {"velocity_modes", "0"}}
            : std::vector<std::pair<const char*, const char*>>{
                  {"lambda_speed", "0"}, {"burn_in", "0"}, {"burn_in_share", "0.5"}, {"ema_decay", "0"}, {"keep_every", "0"}};
    for (const auto& [key, value] : added) kv.emplace(key, value);
  }
  // Version 2 runs trained on every identity of their split.
  if (version < 3 && kind == ConfigKind::Train) kv.emplace("validation_share", "0");
  if (version < 4) {
    // Texts before version 4 have no pose + expression output space and no discriminator augmentation.
    const std::vector<std::pair<const char*, const char*>> added =
        kind == ConfigKind::Model
            ? std::vector<std::pair<const char*, const char*>>{{"output_space", "landmarks"}, {"expression_modes", "16"}, {"expression_bound", "3"}}
            : std::vector<std::pair<const char*, const char*>>{{"d_augment", "0"}, {"d_augment_noise", "0"}};
    for (const auto& [key, value] : added) kv.emplace(key, value);
  }
  // Texts before version 5 have no scaled pose + expression steps and start G from the real velocity.
  if (version < 5) kv.emplace(kind == ConfigKind::Model ? "scaled_steps" : "start_at_rest", "0");
  // Texts before version 6 pull the expression towards the reference itself and have no
  // batch-mean displacement term.
  if (version < 6) kv.emplace(kind == ConfigKind::Model ? "expected_shape_reversion" : "lambda_offset", "0");
  // Texts before version 7 have no variational baselines.
  if (version < 7 && kind == ConfigKind::Model) {
    const std::vector<std::pair<const char*, const char*>> added{
        {"latent", "32"}, {"vae_layers", "2"}, {"kl_weight", "1e-05"}, {"chain_windows", "1"}};
    for (const auto& [key, value] : added) kv.emplace(key, value);
  }
  // Texts before version 8 bound only the decoding of the pose + expression state.
  if (version < 8 && kind == ConfigKind::Model) kv.emplace("bounded_state", "0");
  // Texts before version 9 have no gradient penalty.
  if (version < 9 && kind == ConfigKind::Train) {
    kv.emplace("r1_gamma", "0");
    kv.emplace("r1_step", "0.001");
  }
  // Texts before version 10 bound the expression symmetrically about the reference.
  if (version < 10 && kind == ConfigKind::Model) kv.emplace("expression_range", "0");
  // Texts before version 11 draw every random window's start uniformly, have no noise input and
  // no travel term.
  if (version < 11 && kind == ConfigKind::Model) {
    kv.emplace("start_window", "0");
    kv.emplace("noise_dim", "0");
  }
  if (version < 11 && kind == ConfigKind::Train) {
    kv.emplace("lambda_travel", "0");
    kv.emplace("travel_lag", "10");
  }
  // Texts before version 12 have no continuation spread term.
  if (version < 12 && kind == ConfigKind::Train) kv.emplace("lambda_spread", "0");
  // Texts before version 13 clamp the expected shape's target to the symmetric bound.
  if (version < 13 && kind == ConfigKind::Model) kv.emplace("reversion_room", "0");
  // Texts before version 14 have no room towards the mean shape.
  if (version < 14 && kind == ConfigKind::Model) kv.emplace("return_room", "0");
  // Texts before version 15 scored snapshots with 4 sequences per validation reference.
  if (version < 15 && kind == ConfigKind::Train) kv.emplace("validation_samples", "4");
  // Texts before version 16 judged a snapshot's pace against the validation references' own continuations.
  if (version < 16 && kind == ConfigKind::Train) kv.emplace("speed_against_train", "0");
  // Texts before version 17 took one D step per G step.
  if (version < 17 && kind == ConfigKind::Train) kv.emplace("d_steps", "1");
  kv[kConfigVersionKey] = std::to_string(kConfigVersion);
}

}  // namespace models
SUHMO_END
