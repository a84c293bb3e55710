#pragma once
// Logging with levels and the process name, to stderr:
//   [frontel-tsdf 14:22:01.123 I] integrated frame 42
// The level comes from FRONTEL_LOG_LEVEL (debug, info, warn, error) unless set.

#include <sstream>
#include <string>
#include <string_view>

namespace frontel::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

/// Names the process in every line (default "frontel").
void SetProcessName(std::string name);
const std::string& ProcessName();

void SetLevel(Level level);
Level GetLevel();
bool Enabled(Level level);

/// Parses "debug", "info", "warn" or "error"; throws std::invalid_argument otherwise.
Level ParseLevel(std::string_view text);

/// Writes one line (thread-safe; lines never interleave).
void Write(Level level, std::string_view message);

/// Collects one line with operator<< and writes it when destroyed.
class Line {
 public:
  explicit Line(Level level) : level_(level) {}
  ~Line() { Write(level_, stream_.str()); }
  Line(const Line&) = delete;
  Line& operator=(const Line&) = delete;
  template <class T>
  Line& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  Level level_;
  std::ostringstream stream_;
};

}  // namespace frontel::log

/// FRONTEL_LOG(Info) << "text " << value;  (the arguments are not evaluated below the level)
/// (A one-pass for loop, not if/else: safe inside an unbraced if.)
#define FRONTEL_LOG(severity)                                                                \
  for (bool frontel_log_once_ = ::frontel::log::Enabled(::frontel::log::Level::k##severity); \
       frontel_log_once_; frontel_log_once_ = false)                                         \
  ::frontel::log::Line(::frontel::log::Level::k##severity)
