#include "frontel/common/log.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <stdexcept>
#include <string>

#include <unistd.h>

namespace frontel::log {
namespace {

std::mutex& Mutex() {
  static std::mutex mutex;
  return mutex;
}

std::string& MutableProcessName() {
  static std::string name = "frontel";
  return name;
}

Level LevelFromEnvironment() {
  const char* text = std::getenv("FRONTEL_LOG_LEVEL");
  if (text == nullptr || *text == '\0') return Level::kInfo;
  try {
    return ParseLevel(text);
  } catch (const std::invalid_argument&) {
    std::fprintf(stderr, "FRONTEL_LOG_LEVEL=%s is not one of debug, info, warn, error; using info\n", text);
    return Level::kInfo;
  }
}

std::atomic<int>& CurrentLevel() {
  static std::atomic<int> level{static_cast<int>(LevelFromEnvironment())};
  return level;
}

// FRONTEL_LOG_DIR: every line also goes to DIR/<process>-<pid>.log, opened at
// the first line (the process has named itself by then). Under a supervisor
// the lines reach the sheriff as PM_OUTPUT over a bus that may lose them (the
// chaos run drops 10 % of the datagrams); this copy is complete.
std::FILE* LogFile() {
  static std::FILE* file = [] () -> std::FILE* {
    const char* dir = std::getenv("FRONTEL_LOG_DIR");
    if (dir == nullptr || *dir == '\0') return nullptr;
    const std::string path =
        std::string(dir) + "/" + MutableProcessName() + "-" + std::to_string(getpid()) + ".log";
    std::FILE* f = std::fopen(path.c_str(), "a");
    if (f == nullptr) std::fprintf(stderr, "FRONTEL_LOG_DIR: cannot open %s; logging to stderr only\n", path.c_str());
    return f;
  }();
  return file;
}

char LevelLetter(Level level) {
  switch (level) {
    case Level::kDebug:
      return 'D';
    case Level::kInfo:
      return 'I';
    case Level::kWarn:
      return 'W';
    case Level::kError:
      return 'E';
  }
  return '?';
}

}  // namespace

void SetProcessName(std::string name) {
  std::lock_guard<std::mutex> lock(Mutex());
  MutableProcessName() = std::move(name);
}

const std::string& ProcessName() { return MutableProcessName(); }

void SetLevel(Level level) { CurrentLevel() = static_cast<int>(level); }
Level GetLevel() { return static_cast<Level>(CurrentLevel().load()); }
bool Enabled(Level level) { return static_cast<int>(level) >= CurrentLevel().load(); }

Level ParseLevel(std::string_view text) {
  if (text == "debug") return Level::kDebug;
  if (text == "info") return Level::kInfo;
  if (text == "warn") return Level::kWarn;
  if (text == "error") return Level::kError;
  throw std::invalid_argument("log level '" + std::string(text) + "' is not one of debug, info, warn, error");
}

void Write(Level level, std::string_view message) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const int millis = static_cast<int>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm local{};
  localtime_r(&seconds, &local);
  char stamp[16];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", &local);

  std::lock_guard<std::mutex> lock(Mutex());
  std::fprintf(stderr, "[%s %s.%03d %c] %.*s\n", MutableProcessName().c_str(), stamp, millis,
               LevelLetter(level), static_cast<int>(message.size()), message.data());
  std::fflush(stderr);
  if (std::FILE* file = LogFile()) {
    std::fprintf(file, "[%s %s.%03d %c] %.*s\n", MutableProcessName().c_str(), stamp, millis, LevelLetter(level),
                 static_cast<int>(message.size()), message.data());
    std::fflush(file);
  }
}

}  // namespace frontel::log
