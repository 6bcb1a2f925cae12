#include "core/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace cad2skill {

namespace {

std::string Join(const std::vector<std::string>& items, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += sep;
    out += items[i];
  }
  return out;
}

std::string FormatNumber(double v) { return fmt::format("{}", v); }

std::string Describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "null";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  return "a mapping";
}

bool IsIndex(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

}  // namespace

ConfigError::ConfigError(std::vector<std::string> issues)
    : Error(Join(issues, "\n")), issues_(std::move(issues)) {}

bool Range::Contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  return v <= hi;
}

std::string Range::ToString() const {
  const auto bound = [](double b) {
    return std::isinf(b) ? std::string(b < 0 ? "-inf" : "inf") : FormatNumber(b);
  };
  return fmt::format("{}{}, {}{}", lo_open ? "(" : "[", bound(lo), bound(hi),
                     std::isinf(hi) ? ")" : "]");
}

struct ConfigDocument::State {
  std::string name;
  std::filesystem::path folder;
  YAML::Node root;
  YAML::Node resolved;
  std::vector<std::string> issues;
  std::map<std::string, std::string> overrides;  // key path -> "--set path=value"
};

struct ConfigNode::Impl {
  ConfigDocument::State* doc = nullptr;
  YAML::Node node;      // the mapping; undefined when absent from the file
  YAML::Node resolved;  // where values read from this mapping are recorded
  std::string path;     // "" for the root, else "drop" or "objects[2]"
  YAML::Mark mark;      // where this mapping is (or where its parent is, when absent)
  std::set<std::string> asked;
  bool finished = false;

  std::string KeyPath(std::string_view key) const {
    if (key.empty()) return path.empty() ? "<root>" : path;
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }

  YAML::Node Child(std::string_view key) const {
    if (!node.IsDefined() || !node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& const_node = node;
    // Copy-construct: assigning a missing (zombie) yaml-cpp node throws.
    YAML::Node v = const_node[std::string(key)];
    if (!v.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    return v;
  }

  std::string Where(std::string_view key, const YAML::Node& value) const {
    // An override wins when it set this key or any mapping above it.
    std::string p = KeyPath(key);
    // ... or a key below it (a mapping that only an override made: `--set nonexist.key=1`).
    for (const auto& [set_path, where] : doc->overrides)
      if (set_path.size() > p.size() && set_path.compare(0, p.size(), p) == 0 &&
          (set_path[p.size()] == '.' || set_path[p.size()] == '['))
        return where;
    for (;;) {
      auto it = doc->overrides.find(p);
      if (it != doc->overrides.end()) return it->second;
      const auto cut = p.find_last_of(".[");
      if (cut == std::string::npos) break;
      p = p.substr(0, cut);
    }
    const YAML::Mark m = value.IsDefined() && value.Mark().line >= 0 ? value.Mark() : mark;
    if (m.line < 0) return doc->name;
    return fmt::format("{}:{}:{}", doc->name, m.line + 1, m.column + 1);
  }

  void Fail(std::string_view key, const YAML::Node& value, const std::string& message) {
    doc->issues.push_back(fmt::format("{}: {}: {}", Where(key, value), KeyPath(key), message));
  }

  // Looks a key up and marks it as known. Absent keys give an undefined node.
  YAML::Node Lookup(std::string_view key) {
    asked.insert(std::string(key));
    return Child(key);
  }

  // Looks a value up (a scalar, a list): a key with no value (`key:`, `key: ~`, `--set key=`) is
  // an error, not the default.
  YAML::Node LookupValue(std::string_view key) {
    YAML::Node v = Lookup(key);
    if (v.IsDefined() && v.IsNull()) {
      // A null value's mark is the next token's: name the key's line (reset rebinds; yaml-cpp's
      // assignment would overwrite the node's value).
      YAML::Node at;
      at.reset(v);
      for (const auto& kv : node)
        if (kv.first.IsScalar() && kv.first.Scalar() == key) at.reset(kv.first);
      Fail(key, at, "no value (give one, or leave the key out for the default)");
    }
    return v;
  }

  void Record(std::string_view key, const std::string& text) { resolved[std::string(key)] = text; }
};

ConfigNode::ConfigNode(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigNode::~ConfigNode() = default;
ConfigNode::ConfigNode(ConfigNode&&) noexcept = default;
ConfigNode& ConfigNode::operator=(ConfigNode&&) noexcept = default;

const std::string& ConfigNode::path() const { return impl_->path; }

bool ConfigNode::Has(std::string_view key) const {
  const YAML::Node v = impl_->Child(key);
  return v.IsDefined() && !v.IsNull();
}

void ConfigNode::Read(std::string_view key, double* out, Range range) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    double x = 0;
    if (!v.IsScalar() || !YAML::convert<double>::decode(v, x)) {
      impl_->Fail(key, v, "expected a number, got " + Describe(v));
    } else if (!range.Contains(x)) {
      impl_->Fail(key, v, fmt::format("{} is out of range {}", v.Scalar(), range.ToString()));
    } else {
      *out = x;
    }
  }
  impl_->Record(key, FormatNumber(*out));
}

void ConfigNode::Read(std::string_view key, int* out, Range range) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    long long x = 0;
    if (!v.IsScalar() || !YAML::convert<long long>::decode(v, x)) {
      impl_->Fail(key, v, "expected an integer, got " + Describe(v));
    } else if (!range.Contains(static_cast<double>(x)) || x > std::numeric_limits<int>::max() ||
               x < std::numeric_limits<int>::min()) {
      impl_->Fail(key, v, fmt::format("{} is out of range {}", v.Scalar(), range.ToString()));
    } else {
      *out = static_cast<int>(x);
    }
  }
  impl_->Record(key, std::to_string(*out));
}

void ConfigNode::Read(std::string_view key, std::uint64_t* out) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    unsigned long long x = 0;
    if (!v.IsScalar() || v.Scalar().starts_with("-") ||
        !YAML::convert<unsigned long long>::decode(v, x)) {
      impl_->Fail(key, v, "expected a non-negative integer, got " + Describe(v));
    } else {
      *out = x;
    }
  }
  impl_->Record(key, std::to_string(*out));
}

void ConfigNode::Read(std::string_view key, bool* out) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    bool x = false;
    if (!v.IsScalar() || !YAML::convert<bool>::decode(v, x)) {
      impl_->Fail(key, v, "expected true or false, got " + Describe(v));
    } else {
      *out = x;
    }
  }
  impl_->Record(key, *out ? "true" : "false");
}

void ConfigNode::Read(std::string_view key, std::string* out,
                      const std::vector<std::string>& choices) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    if (!v.IsScalar()) {
      impl_->Fail(key, v, "expected a string, got " + Describe(v));
    } else if (!choices.empty() &&
               std::find(choices.begin(), choices.end(), v.Scalar()) == choices.end()) {
      impl_->Fail(key, v, fmt::format("'{}' is not one of: {}", v.Scalar(), Join(choices, ", ")));
    } else {
      *out = v.Scalar();
    }
  }
  impl_->Record(key, *out);
}

void ConfigNode::Read(std::string_view key, std::vector<std::string>* out,
                      const std::vector<std::string>& choices) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    std::vector<std::string> values;
    bool ok = v.IsSequence() && v.size() > 0;
    for (std::size_t i = 0; ok && i < v.size(); ++i) {
      ok = v[i].IsScalar();
      if (ok) values.push_back(v[i].Scalar());
    }
    if (!ok) {
      impl_->Fail(key, v, "expected a non-empty list of strings, got " + Describe(v));
    } else {
      bool valid = true;
      for (const auto& x : values) {
        if (!choices.empty() && std::find(choices.begin(), choices.end(), x) == choices.end()) {
          impl_->Fail(key, v, fmt::format("'{}' is not one of: {}", x, Join(choices, ", ")));
          valid = false;
        }
      }
      if (valid) *out = values;
    }
  }
  YAML::Node list(YAML::NodeType::Sequence);
  for (const auto& x : *out) list.push_back(x);
  list.SetStyle(YAML::EmitterStyle::Flow);
  impl_->resolved[std::string(key)] = list;
}

void ConfigNode::Read(std::string_view key, Eigen::Vector3d* out, Range range) {
  std::vector<double> x = {out->x(), out->y(), out->z()};
  Read(key, &x, 3, range);
  *out = Eigen::Vector3d(x[0], x[1], x[2]);
}

void ConfigNode::Read(std::string_view key, Eigen::Vector2d* out, Range range) {
  std::vector<double> x = {out->x(), out->y()};
  Read(key, &x, 2, range);
  *out = Eigen::Vector2d(x[0], x[1]);
}

void ConfigNode::Read(std::string_view key, std::vector<double>* out, std::size_t size,
                      Range range) {
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    std::vector<double> values;
    bool ok = v.IsSequence() && v.size() == size;
    for (std::size_t i = 0; ok && i < v.size(); ++i) {
      double x = 0;
      ok = v[i].IsScalar() && YAML::convert<double>::decode(v[i], x);
      values.push_back(x);
    }
    if (!ok) {
      impl_->Fail(key, v, fmt::format("expected a list of {} numbers, got {}", size, Describe(v)));
    } else {
      bool in_range = true;
      for (double x : values) {
        if (!range.Contains(x)) {
          impl_->Fail(key, v,
                      fmt::format("{} is out of range {}", FormatNumber(x), range.ToString()));
          in_range = false;
          break;
        }
      }
      if (in_range) *out = values;
    }
  }
  YAML::Node list(YAML::NodeType::Sequence);
  for (double x : *out) list.push_back(FormatNumber(x));
  list.SetStyle(YAML::EmitterStyle::Flow);
  impl_->resolved[std::string(key)] = list;
}

void ConfigNode::Read(std::string_view key, Distribution* out, Range range) {
  static const std::vector<std::string> kKinds = {"uniform", "normal", "choice", "integers"};
  const YAML::Node v = impl_->LookupValue(key);
  if (v.IsDefined() && !v.IsNull()) {
    double x = 0;
    std::optional<Distribution> parsed;
    if (v.IsScalar()) {
      if (YAML::convert<double>::decode(v, x)) {
        parsed = Distribution::Constant(x);
      } else {
        impl_->Fail(key, v, "expected a number or a distribution, got " + Describe(v));
      }
    } else if (v.IsMap() && v.size() == 1) {
      const std::string kind = v.begin()->first.Scalar();
      const YAML::Node args = v.begin()->second;
      std::vector<double> nums;
      bool ok = args.IsSequence();
      for (std::size_t i = 0; ok && i < args.size(); ++i) {
        ok = args[i].IsScalar() && YAML::convert<double>::decode(args[i], x) && std::isfinite(x);
        nums.push_back(x);
      }
      const auto bad = [&](const std::string& what) {
        impl_->Fail(key, v, fmt::format("{}: expected {}, got {}", kind, what, Describe(args)));
      };
      if (kind == "uniform") {
        if (!ok || nums.size() != 2 || nums[0] > nums[1])
          bad("[lo, hi] with lo <= hi");
        else
          parsed = Distribution::Uniform(nums[0], nums[1]);
      } else if (kind == "normal") {
        if (!ok || nums.size() != 2 || nums[1] < 0)
          bad("[mean, stddev] with stddev >= 0");
        else
          parsed = Distribution::Normal(nums[0], nums[1], range.lo, range.hi);
      } else if (kind == "choice") {
        if (!ok || nums.empty())
          bad("a non-empty list of numbers");
        else
          parsed = Distribution::Choice(nums);
      } else if (kind == "integers") {
        const bool ints = ok && nums.size() == 2 && nums[0] == std::floor(nums[0]) &&
                          nums[1] == std::floor(nums[1]) && nums[0] <= nums[1];
        // Whole numbers a double holds exactly (1e300 does not fit an int64: the cast would be
        // undefined).
        constexpr double kMaxExact = 9007199254740992.0;  // 2^53
        if (!ints)
          bad("[lo, hi], integers with lo <= hi");
        else if (std::abs(nums[0]) > kMaxExact || std::abs(nums[1]) > kMaxExact)
          bad("[lo, hi], integers of at most 2^53 in magnitude");
        else
          parsed = Distribution::Integers(static_cast<std::int64_t>(nums[0]),
                                          static_cast<std::int64_t>(nums[1]));
      } else {
        impl_->Fail(key, v,
                    fmt::format("unknown distribution '{}' (valid: {})", kind, Join(kKinds, ", ")));
      }
    } else {
      impl_->Fail(key, v,
                  "expected a number or a one-key mapping {uniform|normal|choice|integers: [...]}, "
                  "got " +
                      Describe(v));
    }
    if (parsed) {
      const bool normal = parsed->kind() == Distribution::Kind::kNormal;
      const double lo = normal ? parsed->params()[0] : parsed->Min();
      const double hi = normal ? parsed->params()[0] : parsed->Max();
      if (!range.Contains(lo) || !range.Contains(hi)) {
        impl_->Fail(key, v,
                    fmt::format("{} reaches outside the valid range {}", parsed->ToString(),
                                range.ToString()));
      } else {
        *out = *parsed;
      }
    }
  }
  if (out->kind() == Distribution::Kind::kConstant) {
    impl_->Record(key, FormatNumber(out->params()[0]));
  } else {
    impl_->resolved[std::string(key)] = YAML::Load(out->ToString());
  }
}

void ConfigNode::ReadPath(std::string_view key, std::filesystem::path* out) {
  std::string text = out->string();
  Read(key, &text);
  if (Has(key) && !text.empty()) {
    std::filesystem::path p(text);
    *out = p.is_absolute() ? p : (impl_->doc->folder / p).lexically_normal();
  }
}

ConfigNode ConfigNode::Map(std::string_view key) {
  impl_->asked.insert(std::string(key));
  auto child = std::make_unique<Impl>();
  child->doc = impl_->doc;
  child->path = impl_->KeyPath(key);
  const YAML::Node v = impl_->Child(key);
  child->mark = v.IsDefined() && v.Mark().line >= 0 ? v.Mark() : impl_->mark;
  if (v.IsDefined() && !v.IsNull()) {
    if (v.IsMap()) {
      child->node = v;
    } else {
      impl_->Fail(key, v, "expected a mapping, got " + Describe(v));
    }
  }
  impl_->resolved[std::string(key)] = YAML::Node(YAML::NodeType::Map);
  child->resolved = impl_->resolved[std::string(key)];
  return ConfigNode(std::move(child));
}

std::vector<ConfigNode> ConfigNode::Sequence(std::string_view key) {
  impl_->asked.insert(std::string(key));
  std::vector<ConfigNode> out;
  const YAML::Node v = impl_->Child(key);
  YAML::Node list(YAML::NodeType::Sequence);
  impl_->resolved[std::string(key)] = list;
  YAML::Node resolved_list = impl_->resolved[std::string(key)];
  if (!v.IsDefined() || v.IsNull()) return out;
  if (!v.IsSequence()) {
    impl_->Fail(key, v, "expected a list, got " + Describe(v));
    return out;
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    auto child = std::make_unique<Impl>();
    child->doc = impl_->doc;
    child->path = fmt::format("{}[{}]", impl_->KeyPath(key), i);
    const YAML::Node item = v[i];
    child->mark = item.Mark().line >= 0 ? item.Mark() : impl_->mark;
    if (item.IsMap()) {
      child->node = item;
    } else {
      impl_->doc->issues.push_back(fmt::format("{}: {}: expected a mapping, got {}",
                                               impl_->Where(key, item), child->path,
                                               Describe(item)));
    }
    resolved_list.push_back(YAML::Node(YAML::NodeType::Map));
    child->resolved = resolved_list[i];
    out.push_back(ConfigNode(std::move(child)));
  }
  return out;
}

void ConfigNode::Fail(std::string_view key, const std::string& message) {
  impl_->Fail(key, key.empty() ? impl_->node : impl_->Child(key), message);
}

void ConfigNode::Finish() {
  if (impl_->finished) return;
  impl_->finished = true;
  if (!impl_->node.IsDefined() || !impl_->node.IsMap()) return;
  std::vector<std::string> valid(impl_->asked.begin(), impl_->asked.end());
  for (const auto& kv : impl_->node) {
    const std::string k = kv.first.Scalar();
    if (!impl_->asked.contains(k)) {
      impl_->Fail(k, kv.first, fmt::format("unknown key (valid keys: {})", Join(valid, ", ")));
    }
  }
}

// ----------------------------------------------------------------------------- ConfigDocument

ConfigDocument::ConfigDocument(std::unique_ptr<State> state) : state_(std::move(state)) {}
ConfigDocument::~ConfigDocument() = default;
ConfigDocument::ConfigDocument(ConfigDocument&&) noexcept = default;
ConfigDocument& ConfigDocument::operator=(ConfigDocument&&) noexcept = default;

namespace {

void ApplyOverride(ConfigDocument::State& state, const std::string& text) {
  const auto eq = text.find('=');
  const std::string where = "--set " + text;
  if (eq == std::string::npos || eq == 0) {
    state.issues.push_back(where + ": expected key.path=value");
    return;
  }
  const std::string key_path = text.substr(0, eq);
  const std::string value_text = text.substr(eq + 1);
  std::vector<std::string> segments;
  std::stringstream ss(key_path);
  for (std::string seg; std::getline(ss, seg, '.');) {
    if (seg.empty()) {
      state.issues.push_back(where + ": empty segment in key path '" + key_path + "'");
      return;
    }
    segments.push_back(seg);
  }
  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::Exception& e) {
    state.issues.push_back(where + ": value is not valid YAML: " + e.msg);
    return;
  }
  if (!state.root.IsDefined() || state.root.IsNull()) state.root = YAML::Node(YAML::NodeType::Map);
  YAML::Node cur = state.root;
  std::string reported;  // the path in the form errors use: objects[2].unit
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string& seg = segments[i];
    const bool last = i + 1 == segments.size();
    if (cur.IsSequence()) {
      if (!IsIndex(seg) || seg.size() > 9 || std::stoul(seg) >= cur.size()) {
        state.issues.push_back(
            fmt::format("{}: '{}' is not an index of the list at '{}' ({} items)", where, seg,
                        reported, cur.size()));
        return;
      }
      reported += "[" + seg + "]";
      const std::size_t idx = std::stoul(seg);
      if (last) {
        cur[idx] = value;
      } else {
        YAML::Node next = cur[idx];
        cur.reset(next);
      }
    } else {
      if (cur.IsDefined() && !cur.IsNull() && !cur.IsMap()) {
        state.issues.push_back(
            fmt::format("{}: '{}' is not a mapping, cannot set '{}' in it", where, reported, seg));
        return;
      }
      reported += (reported.empty() ? "" : ".") + seg;
      if (last) {
        cur[seg] = value;
      } else {
        if (!cur[seg].IsDefined() || cur[seg].IsNull()) cur[seg] = YAML::Node(YAML::NodeType::Map);
        YAML::Node next = cur[seg];
        cur.reset(next);
      }
    }
  }
  state.overrides[reported] = where;
}

ConfigDocument Finalize(std::unique_ptr<ConfigDocument::State> state,
                        const std::vector<std::string>& overrides) {
  if (state->root.IsDefined() && !state->root.IsNull() && !state->root.IsMap()) {
    throw ConfigError({state->name + ": the top level must be a mapping of keys"});
  }
  for (const auto& o : overrides) ApplyOverride(*state, o);
  if (!state->issues.empty()) throw ConfigError(state->issues);
  state->resolved = YAML::Node(YAML::NodeType::Map);
  return ConfigDocument(std::move(state));
}

}  // namespace

namespace {

// Keys given twice in one mapping (yaml-cpp keeps both and reads the first, so the second value
// would never be checked), anywhere in the tree: "NAME:LINE:COL: PATH: KEY given twice (first at
// line L)".
void FindDuplicateKeys(const YAML::Node& node, const std::string& path, const std::string& name,
                       std::vector<std::string>& issues) {
  if (node.IsMap()) {
    std::map<std::string, int> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "";
      const std::string at = path.empty() ? key : path + "." + key;
      if (kv.first.IsScalar()) {
        const auto [it, fresh] = seen.emplace(key, kv.first.Mark().line + 1);
        if (!fresh)
          issues.push_back(fmt::format("{}:{}:{}: {}: given twice (first at line {})", name,
                                       kv.first.Mark().line + 1, kv.first.Mark().column + 1, at,
                                       it->second));
      }
      FindDuplicateKeys(kv.second, at, name, issues);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      FindDuplicateKeys(node[i], fmt::format("{}[{}]", path, i), name, issues);
  }
}

}  // namespace

ConfigDocument ConfigDocument::LoadString(const std::string& text, const std::string& name,
                                          const std::vector<std::string>& overrides) {
  if (text.size() > kMaxYamlBytes) {
    throw Error(fmt::format("{}: {} bytes; a config is at most {} bytes (is this the right file?)",
                            name, text.size(), kMaxYamlBytes));
  }
  auto state = std::make_unique<State>();
  state->name = name;
  state->folder = std::filesystem::current_path();
  try {
    state->root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw Error(fmt::format("{}:{}:{}: YAML syntax error: {}", name, e.mark.line + 1,
                            e.mark.column + 1, e.msg));
  }
  FindDuplicateKeys(state->root, "", name, state->issues);
  return Finalize(std::move(state), overrides);
}

ConfigDocument ConfigDocument::LoadFile(const std::filesystem::path& file,
                                        const std::vector<std::string>& overrides) {
  if (std::filesystem::is_directory(file))
    throw Error(fmt::format("{}: is a folder, not a config file", file.string()));
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw Error(fmt::format("{}: cannot open config file ({})", file.string(),
                            std::filesystem::exists(file) ? "not readable" : "no such file"));
  }
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(file, ec);
  if (!ec && bytes > kMaxYamlBytes) {
    throw Error(fmt::format("{}: {} bytes; a config is at most {} bytes (is this the right file?)",
                            file.string(), bytes, kMaxYamlBytes));
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  ConfigDocument doc = LoadString(buffer.str(), file.string(), overrides);
  doc.state_->folder = std::filesystem::absolute(file).parent_path();
  return doc;
}

ConfigNode ConfigDocument::Root() {
  auto impl = std::make_unique<ConfigNode::Impl>();
  impl->doc = state_.get();
  impl->node = state_->root.IsMap() ? state_->root : YAML::Node(YAML::NodeType::Map);
  impl->resolved = state_->resolved;
  impl->mark = state_->root.Mark();
  return ConfigNode(std::move(impl));
}

void ConfigDocument::ThrowIfErrors() const {
  if (!state_->issues.empty()) throw ConfigError(state_->issues);
}

std::string ConfigDocument::ResolvedYaml() const {
  YAML::Emitter out;
  out << state_->resolved;
  return std::string(out.c_str()) + "\n";
}

const std::string& ConfigDocument::name() const { return state_->name; }
const std::filesystem::path& ConfigDocument::folder() const { return state_->folder; }

}  // namespace cad2skill
