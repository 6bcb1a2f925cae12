// Strict YAML configuration. A config file is read into typed structs through ConfigNode:
// every key a reader asks for is checked for type and range, every key nobody asked for is an
// unknown key, and all violations of a file are collected and reported at once, each as
// `file:line:col: key.path: message`. Missing keys keep the defaults already in the struct.
// `--set key.path=value` overrides are merged into the document before reading and go through
// the same checks. The document also records every value as read (defaults included), which is
// the resolved config written beside a run's outputs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/distribution.h"
#include "core/error.h"

namespace cad2skill {

// All violations found in one config, one per line.
class ConfigError : public Error {
 public:
  explicit ConfigError(std::vector<std::string> issues);
  const std::vector<std::string>& issues() const { return issues_; }

 private:
  std::vector<std::string> issues_;
};

// A closed interval [lo, hi]; with lo_open, (lo, hi].
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;

  static Range Any() { return {}; }
  static Range Positive() { return {0.0, std::numeric_limits<double>::infinity(), true}; }
  static Range NonNegative() { return {0.0, std::numeric_limits<double>::infinity(), false}; }
  static Range Closed(double lo, double hi) { return {lo, hi, false}; }
  bool Contains(double v) const;
  std::string ToString() const;
};

class ConfigDocument;

// Config and data.yaml files are at most this large: a real one is a few kilobytes, and the YAML
// parser needs about 500 bytes of memory per byte of a long list (a 50 MB file took 6 GB).
inline constexpr std::size_t kMaxYamlBytes = std::size_t{1} << 20;

// A view on one YAML mapping of a document, with the key path that leads to it.
class ConfigNode {
 public:
  ~ConfigNode();
  ConfigNode(ConfigNode&&) noexcept;
  ConfigNode& operator=(ConfigNode&&) noexcept;

  // Each Read looks up `key`; when present it checks and stores the value, when absent it keeps
  // `*out` (the default). Either way the value lands in the resolved config.
  void Read(std::string_view key, double* out, Range range = Range::Any());
  void Read(std::string_view key, int* out, Range range = Range::Any());
  void Read(std::string_view key, std::uint64_t* out);
  void Read(std::string_view key, bool* out);
  // With `choices` non-empty the value must be one of them.
  void Read(std::string_view key, std::string* out, const std::vector<std::string>& choices = {});
  // A non-empty list of strings, each one of `choices` when given.
  void Read(std::string_view key, std::vector<std::string>* out,
            const std::vector<std::string>& choices);
  // A fixed-size list of numbers, e.g. a colour [r, g, b].
  void Read(std::string_view key, std::vector<double>* out, std::size_t size, Range range);
  // A point or vector [x, y, z] (or [x, y]), every component in `range`.
  void Read(std::string_view key, Eigen::Vector3d* out, Range range = Range::Any());
  void Read(std::string_view key, Eigen::Vector2d* out, Range range = Range::Any());
  // A distribution whose every possible sample lies in `range`.
  void Read(std::string_view key, Distribution* out, Range range = Range::Any());
  // A path; relative paths are resolved against the config file's folder.
  void ReadPath(std::string_view key, std::filesystem::path* out);

  bool Has(std::string_view key) const;
  // The mapping under `key`; an absent key gives an empty mapping (every read keeps defaults).
  ConfigNode Map(std::string_view key);
  // The mappings in the sequence under `key`; absent gives none.
  std::vector<ConfigNode> Sequence(std::string_view key);

  // Records a violation at `key` (or at this mapping when key is empty).
  void Fail(std::string_view key, const std::string& message);
  // Reports every key of this mapping that no Read/Map/Sequence asked for.
  void Finish();

  const std::string& path() const;

 private:
  friend class ConfigDocument;
  struct Impl;
  explicit ConfigNode(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A loaded YAML file with its overrides. Throws Error on a missing file or a YAML syntax error
// (with line and column), and ConfigError on a bad `--set`.
class ConfigDocument {
 public:
  static ConfigDocument LoadFile(const std::filesystem::path& file,
                                 const std::vector<std::string>& overrides = {});
  static ConfigDocument LoadString(const std::string& text, const std::string& name,
                                   const std::vector<std::string>& overrides = {});
  ~ConfigDocument();
  ConfigDocument(ConfigDocument&&) noexcept;
  ConfigDocument& operator=(ConfigDocument&&) noexcept;

  ConfigNode Root();
  // Throws ConfigError listing every violation recorded so far, if any.
  void ThrowIfErrors() const;
  // The resolved config as YAML text: every value that was read, defaults included.
  std::string ResolvedYaml() const;
  const std::string& name() const;
  const std::filesystem::path& folder() const;

  // The loaded text and everything recorded while reading it (opaque outside config.cc).
  struct State;
  explicit ConfigDocument(std::unique_ptr<State> state);

 private:
  std::unique_ptr<State> state_;
};

}  // namespace cad2skill
