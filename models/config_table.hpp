// A configuration as a table of settings. Each setting is one row (key, member, range, whether
// it may change on resume, help); the text form, the strict parser, the range checks, the CLI
// flags (apps/settings_cli.hpp) and the resume check are all derived from the rows, so a setting
// is declared once. The key is the C++ member's name; the CLI flag is the key with '-' for '_'.
//
// The rows themselves live in models/model_settings.inc and models/train_settings.inc, which
// both the struct (member and default) and its table are expanded from.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace models {

/// A bad value of one setting. key() is the setting's name, so a caller can name it its own way
/// (the CLI as --flag, a checkpoint reader with the file's path).
class SettingError : public std::invalid_argument {
 public:
  SettingError(const std::string& key, const std::string& problem)
      : std::invalid_argument(key + " " + problem), key_(key), problem_(problem) {}
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string key_, problem_;
};

/// Whether `suhmo train --resume` may change a setting (how long to train, how often to keep
/// snapshots) or not (everything that defines the model and its training numbers).
enum class OnResume { Fixed, MayChange };

/// The allowed values of a numeric setting: from lo to hi, either end open or closed.
struct Range {
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const;  ///< "[0, 1)"
};
inline Range unbounded() { return {}; }
inline Range closed(double lo, double hi) { return {lo, hi, false, false}; }        ///< [lo, hi]
inline Range closed_open(double lo, double hi) { return {lo, hi, false, true}; }    ///< [lo, hi)
inline Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }    ///< (lo, hi]
inline Range open(double lo, double hi) { return {lo, hi, true, true}; }            ///< (lo, hi)
inline Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }

/// The names of an enum's values, specialised next to each enum used in a configuration.
template <class E>
struct EnumNames;  // static const std::vector<std::pair<E, const char*>>& values();

/// Text <-> value for each type a setting can have. Parsing is exact: integers are whole
/// strings of digits within the type's range, doubles finite and fully consumed, booleans
/// 0/1/true/false, enums one of their names. Errors say what is wrong without the key; the
/// table adds it.
namespace setting_codec {

template <class T>
std::string format(const T& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "1" : "0";
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(v);
  } else if constexpr (std::is_floating_point_v<T>) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);  // round-trips every double exactly
    return buf;
  } else if constexpr (std::is_enum_v<T>) {
    for (const auto& [value, name] : EnumNames<T>::values())
      if (value == v) return name;
    return "?";
  } else {  // std::optional<enum>: "same" when unset
    return v ? format(*v) : std::string("same");
  }
}

std::string enum_choices(const std::vector<std::string>& names);  ///< "'a', 'b' or 'c'"

template <class T>
T parse(const std::string& text) {
  if constexpr (std::is_same_v<T, bool>) {
    if (text == "1" || text == "true") return true;
    if (text == "0" || text == "false") return false;
    throw std::invalid_argument("must be 0, 1, true or false, got '" + text + "'");
  } else if constexpr (std::is_integral_v<T>) {
    T v{};
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end)
      throw std::invalid_argument(std::string("must be ") + (std::is_signed_v<T> ? "an integer" : "an unsigned integer") +
                                  " in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                                  std::to_string(std::numeric_limits<T>::max()) + "], got '" + text + "'");
    return v;
  } else if constexpr (std::is_floating_point_v<T>) {
    T v{};
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(v))
      throw std::invalid_argument("must be a finite number, got '" + text + "'");
    return v;
  } else if constexpr (std::is_enum_v<T>) {
    std::vector<std::string> names;
    for (const auto& [value, name] : EnumNames<T>::values()) {
      if (text == name) return value;
      names.push_back(name);
    }
    throw std::invalid_argument("must be " + enum_choices(names) + ", got '" + text + "'");
  } else {
    using E = typename T::value_type;
    if (text == "same") return std::nullopt;
    return parse<E>(text);
  }
}

/// The value as a number for its range check; non-numeric settings have no range.
template <class T>
std::optional<double> number(const T& v) {
  if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>)
    return static_cast<double>(v);
  else
    return std::nullopt;
}

/// What the CLI help shows as the value: INT, NUMBER, or the enum's names.
template <class T>
std::string value_name() {
  if constexpr (std::is_same_v<T, bool>) {
    return "true|false";
  } else if constexpr (std::is_integral_v<T>) {
    return "INT";
  } else if constexpr (std::is_floating_point_v<T>) {
    return "X";
  } else if constexpr (std::is_enum_v<T>) {
    std::string s;
    for (const auto& [value, name] : EnumNames<T>::values()) s += (s.empty() ? "" : "|") + std::string(name);
    return s;
  } else {
    return value_name<typename T::value_type>() + "|same";
  }
}

}  // namespace setting_codec

/// One row of a configuration's table, with its type erased so that one table holds them all.
template <class Config>
struct Setting {
  std::string key;
  std::string help;
  OnResume on_resume;
  bool is_bool;            ///< a CLI switch: --key means true
  std::string value_name;  ///< for the CLI help
  std::string default_text;
  std::function<std::string(const Config&)> get;
  std::function<void(Config&, const std::string&)> set;  ///< throws SettingError
  std::function<void(const Config&)> check_range;        ///< throws SettingError

  std::string flag() const {  ///< the CLI flag, without the leading "--"
    std::string f = key;
    for (char& ch : f)
      if (ch == '_') ch = '-';
    return f;
  }
};

template <class Config, class T>
Setting<Config> make_setting(const char* key, T Config::*member, Range range, OnResume on_resume, const char* help) {
  Setting<Config> s;
  s.key = key;
  s.help = help;
  s.on_resume = on_resume;
  s.is_bool = std::is_same_v<T, bool>;
  s.value_name = setting_codec::value_name<T>();
  s.default_text = setting_codec::format(Config{}.*member);
  s.get = [member](const Config& c) { return setting_codec::format(c.*member); };
  s.set = [member, k = s.key](Config& c, const std::string& text) {
    try {
      c.*member = setting_codec::parse<T>(text);
    } catch (const SettingError&) {
      throw;
    } catch (const std::invalid_argument& e) {
      throw SettingError(k, e.what());
    }
  };
  s.check_range = [member, range, k = s.key](const Config& c) {
    const std::optional<double> v = setting_codec::number(c.*member);
    if (v && !range.contains(*v)) throw SettingError(k, "must be in " + range.text() + ", got " + setting_codec::format(c.*member));
  };
  return s;
}

/// A rule between settings, checked after every setting is in its range. It names the setting
/// the user would change first.
template <class Config>
struct SettingRule {
  const char* key;
  const char* requirement;  ///< "must be even (pairs of sequences)"
  bool (*holds)(const Config&);
};

/// The version of the configuration texts this code writes (the `config_version` key). Texts
/// without the key are version 1. migrate_config_text() brings older texts to this version.
inline constexpr int kConfigVersion = 17;
inline constexpr const char* kConfigVersionKey = "config_version";

using ConfigText = std::map<std::string, std::string>;

/// "key=value" lines into a map; a line without '=', an empty key or a key given twice is an
/// error naming `what` ("model config").
ConfigText split_config_text(const std::string& text, const std::string& what);

/// Which configuration a text is, for the migration.
enum class ConfigKind { Model, Train };
/// Brings a text of any earlier config_version to kConfigVersion in place: the keys later
/// versions added get the value that reproduces what the older code did without them.
void migrate_config_text(ConfigText& text, ConfigKind kind, const std::string& what);

template <class Config>
std::string config_to_text(const std::vector<Setting<Config>>& table, const Config& c) {
  std::string out = std::string(kConfigVersionKey) + "=" + std::to_string(kConfigVersion) + "\n";
  for (const Setting<Config>& s : table) out += s.key + "=" + s.get(c) + "\n";
  return out;
}

template <class Config>
void check_config(const std::vector<Setting<Config>>& table, const std::vector<SettingRule<Config>>& rules, const Config& c) {
  for (const Setting<Config>& s : table) s.check_range(c);
  for (const SettingRule<Config>& r : rules)
    if (!r.holds(c)) throw SettingError(r.key, r.requirement);
}

/// Every key of the table, exactly once, and no other: a missing, unknown or malformed key is
/// an error naming `what`.
template <class Config>
Config config_from_text(const std::vector<Setting<Config>>& table, const std::string& text, ConfigKind kind,
                        const std::string& what) {
  ConfigText kv = split_config_text(text, what);
  migrate_config_text(kv, kind, what);
  kv.erase(kConfigVersionKey);
  Config c;
  for (const Setting<Config>& s : table) {
    auto it = kv.find(s.key);
    if (it == kv.end()) throw std::invalid_argument(what + ": missing key '" + s.key + "'");
    s.set(c, it->second);
    kv.erase(it);
  }
  if (!kv.empty()) throw std::invalid_argument(what + ": unknown key '" + kv.begin()->first + "'");
  return c;
}

template <class Config>
const Setting<Config>* find_setting(const std::vector<Setting<Config>>& table, const std::string& key) {
  for (const Setting<Config>& s : table)
    if (s.key == key) return &s;
  return nullptr;
}

}  // namespace models
SUHMO_END
