#pragma once
// YAML configuration (STYLE.md: one Params struct per component).
//
// A Params struct lists each field once, with its doc and optional check, in
// a Visit member; loading, validation and printing all go through it:
//
//   struct FooParams {
//     double period_s = 1.0;
//     std::string mode = "fast";
//     template <class V> void Visit(V& v) {
//       v("period_s", period_s, "publication period, s", config::Positive<double>());
//       v("mode", mode, "fast or exact", config::OneOf({"fast", "exact"}));
//     }
//   };
//   auto params = config::Load<FooParams>(node, "services.foo");
//
// A field absent from the YAML keeps its default; an unknown key, a value of
// the wrong type, a non-finite number or a failed check throws ConfigError
// naming the full key path. Nested Params (fields with a Visit member) are
// YAML mappings.

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "frontel/common/config_checks.h"

namespace frontel::config {

/// A configuration problem, with the key path where it was found.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& key_path, const std::string& problem)
      : std::runtime_error("config '" + key_path + "': " + problem), key_path_(key_path), problem_(problem) {}
  const std::string& key_path() const { return key_path_; }
  /// What was wrong, without the key (what() says both).
  const std::string& problem() const { return problem_; }

 private:
  std::string key_path_;
  std::string problem_;
};

namespace internal {
/// Accepts any field; only used to detect Params types.
struct AnyVisitor {
  template <class... Args>
  void operator()(Args&&...) {}
};
}  // namespace internal

/// A Params type: a struct with a template <class V> void Visit(V&) member.
template <class T>
concept ParamsType = requires(T& params, internal::AnyVisitor& visitor) {
  params.Visit(visitor);
};
template <class T>
struct IsParams : std::bool_constant<ParamsType<T>> {};

template <class T>
struct IsVector : std::false_type {};
template <class T>
struct IsVector<std::vector<T>> : std::true_type {};

namespace internal {

std::string JoinPath(const std::string& path, const std::string& key);
std::string Describe(const YAML::Node& node);

template <class T>
T ParseScalar(const YAML::Node& node, const std::string& path) {
  if (!node.IsScalar()) {
    throw ConfigError(path, "expected a scalar, got " + Describe(node));
  }
  T value{};
  try {
    value = node.as<T>();
  } catch (const YAML::Exception&) {
    const char* kind = std::is_same_v<T, bool>       ? "true or false"
                       : std::is_integral_v<T>       ? "an integer"
                       : std::is_floating_point_v<T> ? "a number"
                                                     : "a string";
    throw ConfigError(path, std::string("expected ") + kind + ", got '" + node.Scalar() + "'");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) throw ConfigError(path, "must be finite, got '" + node.Scalar() + "'");
  }
  return value;
}

template <class T>
void PrintValue(std::ostream& out, const T& value);

/// Prints a Params struct on one line, "{key = value, ...}" (lists of them).
class InlinePrinter {
 public:
  explicit InlinePrinter(std::ostream& out) : out_(out) {}
  template <class T>
  void operator()(const char* key, T& value, const char* /*doc*/, const Check<T>& = nullptr) {
    out_ << (first_ ? "" : ", ") << key << " = ";
    first_ = false;
    PrintValue(out_, value);
  }

 private:
  std::ostream& out_;
  bool first_ = true;
};

template <class T>
void PrintValue(std::ostream& out, const T& value) {
  if constexpr (IsParams<T>::value) {
    InlinePrinter printer(out);
    out << '{';
    const_cast<T&>(value).Visit(printer);  // Visit only reads here
    out << '}';
  } else if constexpr (std::is_same_v<T, std::string>) {
    out << '"' << value << '"';
  } else if constexpr (std::is_same_v<T, bool>) {
    out << (value ? "true" : "false");
  } else if constexpr (IsVector<T>::value) {
    out << '[';
    for (size_t i = 0; i < value.size(); ++i) {
      if (i) out << ", ";
      PrintValue(out, value[i]);
    }
    out << ']';
  } else if constexpr (std::is_base_of_v<Eigen::MatrixBase<T>, T>) {
    out << '[';
    for (Eigen::Index i = 0; i < value.size(); ++i) out << (i ? ", " : "") << value(i);
    out << ']';
  } else if constexpr (std::is_same_v<T, int8_t> || std::is_same_v<T, uint8_t>) {
    out << static_cast<int>(value);
  } else {
    out << value;
  }
}

}  // namespace internal

/// The name a mapping's key gives: YAML allows a list or a mapping as a key
/// ("{[1, 2]: x}"), which no frontel file has; that is a ConfigError at
/// parent_path, not yaml-cpp's bad conversion.
inline std::string KeyName(const YAML::Node& key, const std::string& parent_path) {
  if (!key.IsScalar()) {
    throw ConfigError(parent_path.empty() ? "(root)" : parent_path,
                      "a key that is not a name: " + internal::Describe(key));
  }
  return key.Scalar();
}

/// Reads a YAML mapping into a Params struct through its Visit member.
class Reader {
 public:
  Reader(YAML::Node node, std::string path) : node_(std::move(node)), path_(std::move(path)) {}

  template <class T>
  void operator()(const char* key, T& value, const char* /*doc*/, const Check<T>& check = nullptr) {
    const std::string path = internal::JoinPath(path_, key);
    seen_.insert(key);
    const YAML::Node child = node_.IsMap() ? node_[key] : YAML::Node();
    if (child.IsDefined() && !child.IsNull()) Read(child, path, value);
    if (check) {
      const std::string problem = check(value);
      if (!problem.empty()) {
        std::ostringstream got;
        if constexpr (!IsParams<T>::value) {
          got << " (got ";
          internal::PrintValue(got, value);
          got << ")";
        }
        throw ConfigError(path, problem + got.str());
      }
    }
  }

  /// Throws ConfigError for the first key of the mapping that no field read.
  void Finish() const {
    if (!node_.IsMap()) return;
    for (const auto& entry : node_) {
      const std::string key = KeyName(entry.first, path_);
      if (!seen_.count(key)) {
        std::string known;
        for (const auto& k : seen_) known += (known.empty() ? "" : ", ") + k;
        throw ConfigError(internal::JoinPath(path_, key), "unknown key (known here: " + known + ")");
      }
    }
  }

 private:
  template <class T>
  static void Read(const YAML::Node& node, const std::string& path, T& value) {
    if constexpr (IsParams<T>::value) {
      if (!node.IsMap()) throw ConfigError(path, "expected a mapping, got " + internal::Describe(node));
      Reader nested(node, path);
      value.Visit(nested);
      nested.Finish();
    } else if constexpr (IsVector<T>::value) {
      if (!node.IsSequence()) throw ConfigError(path, "expected a list, got " + internal::Describe(node));
      T parsed;
      for (size_t i = 0; i < node.size(); ++i) {
        typename T::value_type item{};
        Read(node[i], path + "[" + std::to_string(i) + "]", item);
        parsed.push_back(std::move(item));
      }
      value = std::move(parsed);
    } else if constexpr (std::is_base_of_v<Eigen::MatrixBase<T>, T>) {
      if (!node.IsSequence() || static_cast<Eigen::Index>(node.size()) != value.size()) {
        throw ConfigError(path, "expected a list of " + std::to_string(value.size()) + " numbers, got " +
                                    internal::Describe(node));
      }
      for (Eigen::Index i = 0; i < value.size(); ++i) {
        value(i) = internal::ParseScalar<typename T::Scalar>(node[i], path + "[" + std::to_string(i) + "]");
      }
    } else if constexpr (std::is_same_v<T, int8_t>) {
      const int wide = internal::ParseScalar<int>(node, path);
      if (wide < -128 || wide > 127) throw ConfigError(path, "must fit in int8");
      value = static_cast<int8_t>(wide);
    } else {
      value = internal::ParseScalar<T>(node, path);
    }
  }

  YAML::Node node_;
  std::string path_;
  std::set<std::string> seen_;
};

/// Writes "path.key = value  # doc" lines: the values in effect, at start-up.
class Printer {
 public:
  Printer(std::ostream& out, std::string path) : out_(out), path_(std::move(path)) {}

  template <class T>
  void operator()(const char* key, T& value, const char* doc, const Check<T>& = nullptr) {
    const std::string path = internal::JoinPath(path_, key);
    if constexpr (IsParams<T>::value) {
      Printer nested(out_, path);
      value.Visit(nested);
    } else {
      out_ << path << " = ";
      internal::PrintValue(out_, value);
      out_ << "  # " << doc << '\n';
    }
  }

 private:
  std::ostream& out_;
  std::string path_;
};

/// Parses a YAML file; throws ConfigError (with the file and line) when it
/// cannot be read or parsed.
YAML::Node LoadYamlFile(const std::string& file);

/// Loads Params from a mapping (an undefined or null node gives the defaults).
template <class P>
P Load(const YAML::Node& node, const std::string& path) {
  P params;
  if (!node.IsDefined() || node.IsNull()) {
    Reader defaults(YAML::Node(YAML::NodeType::Map), path);
    params.Visit(defaults);  // still runs the checks on the defaults
    return params;
  }
  if (!node.IsMap()) throw ConfigError(path, "expected a mapping, got " + internal::Describe(node));
  Reader reader(node, path);
  params.Visit(reader);
  reader.Finish();
  return params;
}

/// The values of a Params struct, one "path.key = value  # doc" line each.
template <class P>
std::string ToString(P params, const std::string& path) {
  std::ostringstream out;
  Printer printer(out, path);
  params.Visit(printer);
  return out.str();
}

}  // namespace frontel::config
