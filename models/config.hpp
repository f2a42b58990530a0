// The configuration of a SUHMo model: architecture, ablation switches and the discriminator's
// window distribution. Saved in every checkpoint (as key=value text) so a run directory fully
// describes its model. The settings are the rows of models/model_settings.inc.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "autograd/real.hpp"
#include "models/config_table.hpp"

SUHMO_BEGIN
namespace models {

/// The generator: SUHMo's two (rnn, transformer) and the paper's two learned baselines, the
/// variational models ACTOR (models/actor.hpp) and HiT-DVAE (models/hitdvae.hpp).
enum class Variant { Rnn, Transformer, Actor, HitDvae };
/// ACTOR and HiT-DVAE: trained as VAEs (models/vae_trainer.hpp), not as GANs.
inline bool is_variational(Variant v) { return v == Variant::Actor || v == Variant::HitDvae; }
enum class WindowMode {
  Random,  ///< paper eq. 3: tau ~ U{min_window..L}, t ~ U{0..L-tau}, a few draws per step (default)
  Grid,    ///< the authors' code: every window of tau in {5,10,20,40}, stride tau/2, equal weight per scale
  Full,    ///< no multi-scale: one window covering the whole sequence (ablation)
};

/// What G's head predicts per frame (ModelConfig::output_space).
enum class OutputSpace {
  Landmarks,       ///< a velocity of the 136 coordinates (the paper)
  PoseExpression,  ///< a step of [log-scale, rotation, t_x, t_y, expression coefficients]
};

template <>
struct EnumNames<OutputSpace> {
  static const std::vector<std::pair<OutputSpace, const char*>>& values();
};
template <>
struct EnumNames<Variant> {
  static const std::vector<std::pair<Variant, const char*>>& values();
};
template <>
struct EnumNames<WindowMode> {
  static const std::vector<std::pair<WindowMode, const char*>>& values();
};

struct ModelConfig {
#define SUHMO_SETTING(type, name, default_value, range, on_resume, help) type name = default_value;
#include "models/model_settings.inc"
#undef SUHMO_SETTING

  /// The sequence discriminators' kind: d_variant, or the generator's when it is unset.
  Variant discriminator_variant() const { return d_variant.value_or(variant); }

  /// key=value lines; parse() accepts exactly what to_text() writes, and the texts of older
  /// versions (migrate_config_text).
  std::string to_text() const;
  /// Throws std::invalid_argument on a malformed, missing or unknown key or a value out of range.
  static ModelConfig parse(const std::string& text);
  /// Throws SettingError naming the setting when a value is out of range.
  void validate() const;

  static const std::vector<Setting<ModelConfig>>& settings();
};

const char* to_string(Variant v);
const char* to_string(WindowMode w);
/// Throws std::invalid_argument "variant must be 'rnn', 'transformer', ... got ...".
Variant parse_variant(const std::string& s);

}  // namespace models
SUHMO_END
