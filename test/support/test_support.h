#pragma once
// Helpers shared by the tests: where the sources, build and data are
// (paths.h), and the guard that keeps bus tests inside a private network
// namespace.

#include <string>
#include <vector>

#include "support/paths.h"

namespace frontel::test {

/// Network interfaces of this process's network namespace.
std::vector<std::string> NetworkInterfaces();

/// "" when this process runs inside `frontel isolated` (a namespace with
/// loopback only and FRONTEL_ISOLATED=1); else the reason it does not.
std::string WhyNotIsolated();

}  // namespace frontel::test

/// First statement of every bus test: fails it, with the reason, outside a
/// private network namespace. Never falls back to the host network.
#define FRONTEL_REQUIRE_ISOLATED_NETWORK()                                    \
  do {                                                                        \
    const std::string why = ::frontel::test::WhyNotIsolated();                \
    if (!why.empty()) {                                                       \
      FAIL() << "bus test refused to run: " << why                            \
             << " (run it through `frontel isolated` or `frontel test bus`)"; \
    }                                                                         \
  } while (0)

namespace frontel::test {

/// A child process for multi-process tests; killed if still running when
/// destroyed.
class ChildProcess {
 public:
  /// Starts argv[0] (searched in PATH) with its output going to ours.
  explicit ChildProcess(const std::vector<std::string>& argv);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  int pid() const { return pid_; }
  bool Running();
  void Signal(int signal);
  /// Waits up to timeout_s; returns the exit code, 128 + signal if killed by
  /// one, or -1 if still running.
  int Wait(double timeout_s);

 private:
  int pid_ = -1;
  int status_ = -1;
  bool exited_ = false;
};

}  // namespace frontel::test
