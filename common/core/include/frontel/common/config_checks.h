#pragma once
// Value checks for Params::Visit (see config.h). A check returns "" when the
// value is fine, else the reason, which the loader reports with the key path.

#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace frontel::config {

template <class T>
using Check = std::function<std::string(const T&)>;

template <class T>
Check<T> Positive() {
  return [](const T& v) { return v > T{} ? std::string() : std::string("must be > 0"); };
}

template <class T>
Check<T> NonNegative() {
  return [](const T& v) { return v >= T{} ? std::string() : std::string("must be >= 0"); };
}

template <class T>
Check<T> InRange(T lo, T hi) {
  return [lo, hi](const T& v) {
    if (v >= lo && v <= hi) return std::string();
    std::ostringstream why;
    why << "must be in [" << lo << ", " << hi << "]";
    return why.str();
  };
}

inline Check<std::string> NonEmpty() {
  return [](const std::string& v) { return v.empty() ? std::string("must not be empty") : std::string(); };
}

inline Check<std::string> OneOf(std::vector<std::string> allowed) {
  return [allowed](const std::string& v) {
    for (const auto& a : allowed) {
      if (v == a) return std::string();
    }
    std::string why = "must be one of";
    for (const auto& a : allowed) why += " '" + a + "'";
    return why;
  };
}

}  // namespace frontel::config
