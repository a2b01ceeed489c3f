#include "cardiobo/io/config_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

std::string format_number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void reject_duplicate_keys(const YAML::Node& node, const std::string& source, const std::string& path,
                           std::set<int>& visited);

/// Places @p value at the dotted @p key, creating intermediate mappings. Nodes made here carry
/// no source mark, which is how messages later tell "command line" from a line of the file.
void apply_override(YAML::Node root, const ConfigOverride& override_entry) {
  std::vector<std::string> parts;
  std::stringstream stream(override_entry.key);
  std::string part;
  while (std::getline(stream, part, '.')) parts.push_back(part);
  YAML::Node value;
  try {
    value = YAML::Load(override_entry.value);
  } catch (const YAML::Exception& e) {
    throw ConfigError("command line: " + override_entry.key + ": value '" + override_entry.value +
                      "' is not valid YAML: " + e.msg);
  }
  // A value such as "{[a]: 1}" gets the checks the file had: the readers look keys up as
  // strings, which yaml-cpp cannot make of a mapping or sequence key.
  std::set<int> visited;
  reject_duplicate_keys(value, "command line", override_entry.key, visited);
  std::vector<YAML::Node> chain{root};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (next.IsDefined() && !next.IsNull() && !next.IsMap()) {
      throw ConfigError("command line: " + override_entry.key + ": '" + parts[i] + "' is not a mapping");
    }
    if (!next.IsDefined() || next.IsNull()) {
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    }
    chain.push_back(next);
  }
  chain.back()[parts.back()] = value;
}

/// yaml-cpp keeps both copies of a repeated key and answers with the first: a silent typo trap.
/// @p visited: the text positions of the maps and sequences already checked. An alias (*name) is
/// the node its anchor (&name) defined, at the anchor's position; walking it again would cost
/// exponential time in the nesting of aliases of aliases, and finds nothing new.
void reject_duplicate_keys(const YAML::Node& node, const std::string& source, const std::string& path,
                           std::set<int>& visited) {
  if (!node.IsSequence() && !node.IsMap()) return;
  if (!visited.insert(node.Mark().pos).second) return;
  if (node.IsSequence()) {
    for (const auto& item : node) reject_duplicate_keys(item, source, path, visited);
    return;
  }
  std::map<std::string, int> first_line;
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) {
      throw ConfigError(source + ":" + std::to_string(it->first.Mark().line + 1) + ": " +
                        (path.empty() ? std::string("top level") : path) + ": a key must be a plain name, not a " +
                        (it->first.IsMap() ? "mapping" : it->first.IsSequence() ? "sequence" : "null"));
    }
    const std::string key = it->first.as<std::string>();
    const std::string full = path.empty() ? key : path + "." + key;
    const int line = it->first.Mark().line + 1;
    auto [previous, inserted] = first_line.emplace(key, line);
    if (!inserted) {
      throw ConfigError(source + ":" + std::to_string(line) + ": " + full + ": duplicate key (first on line " +
                        std::to_string(previous->second) + ")");
    }
    reject_duplicate_keys(it->second, source, full, visited);
  }
}

}  // namespace

ConfigOverride parse_override(const std::string& text) {
  auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
    throw ConfigError("command line: --set " + text + ": expected key.path=value");
  }
  ConfigOverride result{text.substr(0, eq), text.substr(eq + 1)};
  if (result.key.front() == '.' || result.key.back() == '.' || result.key.find("..") != std::string::npos) {
    throw ConfigError("command line: --set " + text + ": malformed key '" + result.key + "'");
  }
  return result;
}

ConfigNode::ConfigNode(std::shared_ptr<const std::string> source, std::shared_ptr<const std::set<std::string>> overridden,
                       std::unique_ptr<YAML::Node> node, std::string path, int line)
    : source_(std::move(source)),
      overridden_(std::move(overridden)),
      node_(std::move(node)),
      path_(std::move(path)),
      line_(line) {}

ConfigNode::~ConfigNode() = default;
ConfigNode::ConfigNode(ConfigNode&&) noexcept = default;
ConfigNode& ConfigNode::operator=(ConfigNode&&) noexcept = default;

ConfigNode ConfigNode::parse(const std::string& yaml_text, const std::string& source,
                             const std::vector<ConfigOverride>& overrides) {
  auto source_name = std::make_shared<const std::string>(source);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull()) {
    root = YAML::Node(YAML::NodeType::Map);
  }
  if (!root.IsMap()) {
    throw ConfigError(source + ":" + std::to_string(root.Mark().line + 1) + ": the config must be a mapping of keys");
  }
  std::set<int> visited;
  reject_duplicate_keys(root, source, "", visited);
  auto overridden = std::make_shared<std::set<std::string>>();
  for (const auto& override_entry : overrides) {
    apply_override(root, override_entry);
    overridden->insert(override_entry.key);
  }
  return ConfigNode(source_name, overridden, std::make_unique<YAML::Node>(root), "", 0);
}

ConfigNode ConfigNode::load(const std::string& path, const std::vector<ConfigOverride>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), path, overrides);
}

std::string ConfigNode::full_key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

std::string ConfigNode::location(const std::string& key) const {
  // A key set by --set (or one inside a mapping that --set created) is reported as such.
  for (std::string prefix = full_key(key); !prefix.empty();) {
    if (overridden_ && overridden_->count(prefix)) return "command line";
    const auto dot = prefix.find_last_of('.');
    prefix = dot == std::string::npos ? "" : prefix.substr(0, dot);
  }
  int line = line_;
  bool from_command_line = false;
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    if (it->first.as<std::string>() == key) {
      const YAML::Mark mark = it->second.Mark();
      if (mark.is_null()) {
        from_command_line = true;
      } else {
        line = mark.line;
      }
      break;
    }
  }
  if (from_command_line) return "command line";
  return *source_ + ":" + std::to_string(line + 1);
}

void ConfigNode::fail(const std::string& key, const std::string& problem) const {
  throw ConfigError(location(key) + ": " + full_key(key) + ": " + problem);
}

bool ConfigNode::has(const std::string& key) const {
  const YAML::Node& node = *node_;
  return node[key].IsDefined() && !node[key].IsNull();
}

double ConfigNode::number(const std::string& key, double fallback, double min, double max) {
  read_keys_.insert(key);
  if (!has(key)) return fallback;
  double value = 0.0;
  const YAML::Node& node = *node_;
  YAML::Node item = node[key];
  if (!item.IsScalar()) fail(key, "expected a number");
  try {
    value = item.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "expected a number, got '" + item.Scalar() + "'");
  }
  if (!std::isfinite(value)) fail(key, "must be finite");
  if (value < min || value > max) {
    fail(key, format_number(value) + " is out of range [" + format_number(min) + ", " + format_number(max) + "]");
  }
  return value;
}

long long ConfigNode::integer(const std::string& key, long long fallback, long long min, long long max) {
  read_keys_.insert(key);
  if (!has(key)) return fallback;
  const YAML::Node& node = *node_;
  YAML::Node item = node[key];
  if (!item.IsScalar()) fail(key, "expected an integer");
  long long value = 0;
  try {
    value = item.as<long long>();
  } catch (const YAML::Exception&) {
    fail(key, "expected an integer, got '" + item.Scalar() + "'");
  }
  if (value < min || value > max) {
    fail(key, std::to_string(value) + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return value;
}

bool ConfigNode::flag(const std::string& key, bool fallback) {
  read_keys_.insert(key);
  if (!has(key)) return fallback;
  const YAML::Node& node = *node_;
  YAML::Node item = node[key];
  try {
    if (!item.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "");
    return item.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false");
  }
}

std::string ConfigNode::text(const std::string& key, const std::string& fallback,
                             const std::vector<std::string>& allowed) {
  read_keys_.insert(key);
  std::string value = fallback;
  if (has(key)) {
    const YAML::Node& node = *node_;
    YAML::Node item = node[key];
    if (!item.IsScalar()) fail(key, "expected a string");
    value = item.Scalar();
  }
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& option : allowed) {
      ok = ok || option == value;
      list += (list.empty() ? "" : ", ") + option;
    }
    if (!ok) fail(key, "'" + value + "' is not one of: " + list);
  }
  return value;
}

std::array<double, 3> ConfigNode::vector3(const std::string& key, const std::array<double, 3>& fallback, double min,
                                          double max) {
  read_keys_.insert(key);
  if (!has(key)) return fallback;
  const YAML::Node& node = *node_;
  YAML::Node item = node[key];
  if (!item.IsSequence() || item.size() != 3) fail(key, "expected a list of three numbers [x, y, z]");
  std::array<double, 3> value{};
  for (size_t i = 0; i < 3; ++i) {
    try {
      value[i] = item[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + " is not a number");
    }
    if (!std::isfinite(value[i]) || value[i] < min || value[i] > max) {
      fail(key, "element " + std::to_string(i) + " = " + format_number(value[i]) + " is out of range [" +
                    format_number(min) + ", " + format_number(max) + "]");
    }
  }
  return value;
}

std::vector<long long> ConfigNode::integers(const std::string& key, const std::vector<long long>& fallback,
                                           long long min, long long max) {
  read_keys_.insert(key);
  if (!has(key)) return fallback;
  const YAML::Node& node = *node_;
  const YAML::Node found = node[key];
  YAML::Node item(YAML::NodeType::Sequence);
  if (found.IsScalar()) {
    item.push_back(found);
  } else if (found.IsSequence()) {
    item = found;
  } else {
    fail(key, "expected a list of integers");
  }
  std::vector<long long> values;
  for (size_t i = 0; i < item.size(); ++i) {
    long long value = 0;
    try {
      value = item[i].as<long long>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + " is not an integer");
    }
    if (value < min || value > max) {
      fail(key, "element " + std::to_string(i) + " = " + std::to_string(value) + " is out of range [" +
                    std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    values.push_back(value);
  }
  return values;
}

ConfigNode ConfigNode::child(const std::string& key) {
  read_keys_.insert(key);
  const YAML::Node& node = *node_;
  const YAML::Node found = node[key];
  const bool present = found.IsDefined() && !found.IsNull();
  if (present && !found.IsMap()) fail(key, "expected a mapping of keys");
  // A fresh node for an absent mapping: yaml-cpp's placeholder for a missing key cannot be assigned to.
  auto item = std::make_unique<YAML::Node>(present ? found : YAML::Node(YAML::NodeType::Map));
  const int line = present && !found.Mark().is_null() ? found.Mark().line : line_;
  return ConfigNode(source_, overridden_, std::move(item), full_key(key), line);
}

std::vector<ConfigNode> ConfigNode::children(const std::string& key, bool* present) {
  read_keys_.insert(key);
  const YAML::Node& node = *node_;
  const YAML::Node found = node[key];
  const bool given = found.IsDefined() && !found.IsNull();
  if (present) *present = given;
  std::vector<ConfigNode> items;
  if (!given) return items;
  if (!found.IsSequence()) fail(key, "expected a list of mappings");
  for (size_t i = 0; i < found.size(); ++i) {
    const YAML::Node item = found[i];
    const std::string item_key = full_key(key) + "[" + std::to_string(i) + "]";
    if (!item.IsMap()) {
      const int line = item.Mark().is_null() ? line_ : item.Mark().line;
      throw ConfigError(*source_ + ":" + std::to_string(line + 1) + ": " + item_key + ": expected a mapping of keys");
    }
    const int line = item.Mark().is_null() ? line_ : item.Mark().line;
    items.push_back(ConfigNode(source_, overridden_, std::make_unique<YAML::Node>(item), item_key, line));
  }
  return items;
}

void ConfigNode::reject_unknown_keys() const {
  std::string known;
  for (const auto& key : read_keys_) known += (known.empty() ? "" : ", ") + key;
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    std::string key = it->first.as<std::string>();
    if (read_keys_.count(key) == 0) {
      const bool from_command_line = it->first.Mark().is_null() || (overridden_ && overridden_->count(full_key(key)));
      std::string where = from_command_line ? "command line" : *source_ + ":" + std::to_string(it->first.Mark().line + 1);
      throw ConfigError(where + ": " + full_key(key) + ": unknown key (known here: " + known + ")");
    }
  }
}

}  // namespace cardiobo
