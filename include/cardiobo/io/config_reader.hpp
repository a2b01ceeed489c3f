#pragma once
/// @file io/config_reader.hpp
/// @brief Typed, checked access to YAML configs. Every error reads "file:line: key.path: problem";
///        keys that no reader asked for are reported as unknown, so a typo never passes silently.

#include <array>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace YAML {
class Node;
}

namespace cardiobo {

/// @brief A command-line override "key.path=value" (the value is parsed as YAML).
struct ConfigOverride {
  std::string key;
  std::string value;
};

/// @brief Parses "a.b=value" into a ConfigOverride; ConfigError for anything else.
ConfigOverride parse_override(const std::string& text);

/// @brief One YAML mapping of a config with the keys already read remembered.
class ConfigNode {
 public:
  /// @brief Parses @p yaml_text (named @p source in messages), then applies @p overrides on top.
  static ConfigNode parse(const std::string& yaml_text, const std::string& source,
                          const std::vector<ConfigOverride>& overrides = {});
  /// @brief Reads the file at @p path (ConfigError "<path>: cannot open" when it cannot).
  static ConfigNode load(const std::string& path, const std::vector<ConfigOverride>& overrides = {});

  ~ConfigNode();
  ConfigNode(ConfigNode&&) noexcept;
  ConfigNode& operator=(ConfigNode&&) noexcept;

  /// @brief True when @p key is present in this mapping.
  bool has(const std::string& key) const;
  /// @brief A real number in [min, max].
  double number(const std::string& key, double fallback, double min, double max);
  /// @brief An integer in [min, max].
  long long integer(const std::string& key, long long fallback, long long min, long long max);
  /// @brief true/false.
  bool flag(const std::string& key, bool fallback);
  /// @brief A string; when @p allowed is non-empty it must be one of them.
  std::string text(const std::string& key, const std::string& fallback, const std::vector<std::string>& allowed = {});
  /// @brief A sequence of three real numbers, each in [min, max].
  std::array<double, 3> vector3(const std::string& key, const std::array<double, 3>& fallback, double min, double max);
  /// @brief A sequence of integers, each in [min, max].
  std::vector<long long> integers(const std::string& key, const std::vector<long long>& fallback, long long min,
                                  long long max);
  /// @brief A nested mapping (an empty one, all defaults, when absent).
  ConfigNode child(const std::string& key);
  /// @brief A sequence of mappings ("key[0]", "key[1]", ... in messages); @p present tells
  ///        whether the key was given at all.
  std::vector<ConfigNode> children(const std::string& key, bool* present = nullptr);

  /// @brief Throws ConfigError for the first key of this mapping that nothing asked for.
  void reject_unknown_keys() const;
  /// @brief Builds the "file:line: key.path: problem" message for @p key (line of the key when known).
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;
  /// @brief True when @p key of this mapping was set on the command line (--set or a flag).
  bool from_command_line(const std::string& key) const { return location(key) == "command line"; }
  /// @brief The dotted path of this mapping ("" at the top).
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  ConfigNode(std::shared_ptr<const std::string> source, std::shared_ptr<const std::set<std::string>> overridden,
             std::unique_ptr<YAML::Node> node, std::string path, int line);
  std::string location(const std::string& key) const;
  std::string full_key(const std::string& key) const;

  std::shared_ptr<const std::string> source_;
  std::shared_ptr<const std::set<std::string>> overridden_;  ///< dotted keys set on the command line
  std::unique_ptr<YAML::Node> node_;
  std::string path_;
  int line_ = -1;
  std::set<std::string> read_keys_;
};

}  // namespace cardiobo
