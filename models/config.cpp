#include "models/config.hpp"

SUHMO_BEGIN
namespace models {

const std::vector<std::pair<Variant, const char*>>& EnumNames<Variant>::values() {
  static const std::vector<std::pair<Variant, const char*>> names{{Variant::Rnn, "rnn"},
                                                                  {Variant::Transformer, "transformer"},
                                                                  {Variant::Actor, "actor"},
                                                                  {Variant::HitDvae, "hitdvae"}};
  return names;
}

const std::vector<std::pair<WindowMode, const char*>>& EnumNames<WindowMode>::values() {
  static const std::vector<std::pair<WindowMode, const char*>> names{
      {WindowMode::Random, "random"}, {WindowMode::Grid, "grid"}, {WindowMode::Full, "full"}};
  return names;
}

const std::vector<std::pair<OutputSpace, const char*>>& EnumNames<OutputSpace>::values() {
  static const std::vector<std::pair<OutputSpace, const char*>> names{{OutputSpace::Landmarks, "landmarks"},
                                                                      {OutputSpace::PoseExpression, "pose_expression"}};
  return names;
}

const char* to_string(Variant v) {
  for (const auto& [value, name] : EnumNames<Variant>::values())
    if (value == v) return name;
  return "?";
}

const char* to_string(WindowMode w) {
  for (const auto& [value, name] : EnumNames<WindowMode>::values())
    if (value == w) return name;
  return "?";
}

Variant parse_variant(const std::string& s) {
  try {
    return setting_codec::parse<Variant>(s);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("variant ") + e.what());
  }
}

const std::vector<Setting<ModelConfig>>& ModelConfig::settings() {
  static const std::vector<Setting<ModelConfig>> table{
#define SUHMO_SETTING(type, name, default_value, range, on_resume, help) \
  make_setting(#name, &ModelConfig::name, range, OnResume::on_resume, help),
#include "models/model_settings.inc"
#undef SUHMO_SETTING
  };
  return table;
}

namespace {
/// The rules between settings; each row's own range is in models/model_settings.inc.
const std::vector<SettingRule<ModelConfig>>& model_rules() {
  static const std::vector<SettingRule<ModelConfig>> rules{
      {"min_window", "must be at most pred_len", [](const ModelConfig& c) { return c.min_window <= c.pred_len; }},
      {"noise_dim", "must be 0 with the variational baselines (they have their own latents)",
       [](const ModelConfig& c) { return c.noise_dim == 0 || !is_variational(c.variant); }},
      {"start_window", "needs windows random (the grid and the full window already begin at the start)",
       [](const ModelConfig& c) { return !c.start_window || c.windows == WindowMode::Random; }},
      {"velocity_modes", "must be 0 with delta (velocity modes are defined for the velocity generator)",
       [](const ModelConfig& c) { return !(c.delta && c.velocity_modes > 0); }},
      {"mean_reversion", "must be 0 with delta (mean reversion is defined for the velocity generator)",
       [](const ModelConfig& c) { return !(c.delta && c.mean_reversion > 0); }},
      {"output_space", "must be landmarks with delta (pose_expression is defined for the velocity generator)",
       [](const ModelConfig& c) { return !(c.delta && c.output_space == OutputSpace::PoseExpression); }},
      {"velocity_modes", "must be 0 with output_space pose_expression (it replaces the velocity)",
       [](const ModelConfig& c) { return !(c.output_space == OutputSpace::PoseExpression && c.velocity_modes > 0); }},
      {"scaled_steps", "needs output_space pose_expression (it scales the pose + expression step)",
       [](const ModelConfig& c) { return !c.scaled_steps || c.output_space == OutputSpace::PoseExpression; }},
      {"bounded_state", "needs output_space pose_expression and expression_bound > 0 (it bounds the pose + expression state)",
       [](const ModelConfig& c) {
         return !c.bounded_state || (c.output_space == OutputSpace::PoseExpression && c.expression_bound > 0);
       }},
      {"expression_range", "needs output_space pose_expression with bounded_state (it narrows the bounded state's range)",
       [](const ModelConfig& c) { return c.expression_range == 0 || (c.output_space == OutputSpace::PoseExpression && c.bounded_state); }},
      {"expression_range", "cannot be combined with expected_shape_reversion (both set mean reversion's target)",
       [](const ModelConfig& c) { return c.expression_range == 0 || !c.expected_shape_reversion; }},
      {"reversion_room", "needs expected_shape_reversion, bounded_state and expression_bound > 0 (it widens the bounded state's room towards the target)",
       [](const ModelConfig& c) { return !c.reversion_room || (c.expected_shape_reversion && c.bounded_state && c.expression_bound > 0); }},
      {"return_room", "needs reversion_room (it widens that room further, towards the train mean shape)",
       [](const ModelConfig& c) { return !c.return_room || c.reversion_room; }},
      {"expected_shape_reversion", "needs output_space pose_expression and mean_reversion > 0 (it moves the reversion's target)",
       [](const ModelConfig& c) {
         return !c.expected_shape_reversion || (c.output_space == OutputSpace::PoseExpression && c.mean_reversion > 0);
       }},
      {"delta", "is defined for the rnn variant only", [](const ModelConfig& c) { return !(c.delta && c.variant != Variant::Rnn); }},
      {"d_variant", "must be rnn, transformer or same (the discriminators are SUHMo's)",
       [](const ModelConfig& c) { return !c.d_variant || !is_variational(*c.d_variant); }},
      // The variational baselines predict landmarks directly, as the paper trained them.
      {"output_space", "must be landmarks for actor and hitdvae",
       [](const ModelConfig& c) { return !(is_variational(c.variant) && c.output_space != OutputSpace::Landmarks); }},
      {"velocity_modes", "must be 0 for actor and hitdvae (a SUHMo generator option)",
       [](const ModelConfig& c) { return !(is_variational(c.variant) && c.velocity_modes > 0); }},
      {"mean_reversion", "must be 0 for actor and hitdvae (a SUHMo generator option)",
       [](const ModelConfig& c) { return !(is_variational(c.variant) && c.mean_reversion > 0); }},
      {"anchor_input", "must be 0 for actor and hitdvae (a SUHMo generator option)",
       [](const ModelConfig& c) { return !(is_variational(c.variant) && c.anchor_input); }},
  };
  return rules;
}
}  // namespace

std::string ModelConfig::to_text() const { return config_to_text(settings(), *this); }

ModelConfig ModelConfig::parse(const std::string& text) {
  ModelConfig c = config_from_text(settings(), text, ConfigKind::Model, "model config");
  c.validate();
  return c;
}

void ModelConfig::validate() const { check_config(settings(), model_rules(), *this); }

}  // namespace models
SUHMO_END
