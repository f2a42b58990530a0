// A configuration table (models/config_table.hpp) as command-line flags: one flag per setting,
// named as the setting with '-' for '_', taking its value as text so that the flag and the
// config text share one parser. A boolean flag alone means true (--augment), and takes
// --augment=false.
#pragma once

#include <cxxopts.hpp>
#include <functional>
#include <string>
#include <vector>

#include "apps/command.hpp"
#include "models/config_table.hpp"

namespace suhmo::cli {

/// The error as the CLI names it: "--lambda-speed must be in [0, inf], got -1".
inline UsageError usage_error(const models::SettingError& e) {
  std::string flag = e.key();
  for (char& ch : flag)
    if (ch == '_') ch = '-';
  return UsageError("--" + flag + " " + e.problem());
}

/// One option per setting in `group`; the help ends with the default and `note(key)`.
template <class Config>
void add_setting_options(cxxopts::Options& opts, const std::string& group, const std::vector<models::Setting<Config>>& table,
                         const std::function<std::string(const std::string& key)>& note) {
  auto adder = opts.add_options(group);
  for (const models::Setting<Config>& s : table) {
    auto value = cxxopts::value<std::string>();
    if (s.is_bool) value->implicit_value("true");
    const std::string default_text = !s.is_bool ? s.default_text : s.default_text == "1" ? "true" : "false";
    adder(s.flag(), s.help + " (default: " + default_text + note(s.key) + ")", value, s.value_name);
  }
}

/// The settings given on the command line, copied into `c`; `only_may_change` (on --resume)
/// refuses a Fixed one instead.
template <class Config>
void copy_setting_flags(const cxxopts::ParseResult& a, const std::vector<models::Setting<Config>>& table, Config& c,
                        bool only_may_change) {
  for (const models::Setting<Config>& s : table) {
    if (!a.count(s.flag())) continue;
    if (only_may_change && s.on_resume == models::OnResume::Fixed)
      throw UsageError("--" + s.flag() + " cannot change on --resume (the run's configuration is in its checkpoint)");
    try {
      s.set(c, a[s.flag()].template as<std::string>());
    } catch (const models::SettingError& e) {
      throw usage_error(e);
    }
  }
}

/// Whether the setting `key` was given on the command line.
inline bool flag_given(const cxxopts::ParseResult& a, std::string key) {
  for (char& ch : key)
    if (ch == '_') ch = '-';
  return a.count(key) > 0;
}

}  // namespace suhmo::cli
