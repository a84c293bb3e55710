#include "frontel/common/process.h"

#include <csignal>
#include <cstdio>
#include <exception>

namespace frontel {
namespace {

volatile std::sig_atomic_t g_stop_requested = 0;

void OnStopSignal(int) { g_stop_requested = 1; }

}  // namespace

void InstallStopSignals() {
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

bool StopRequested() { return g_stop_requested != 0; }

int RunMain(const char* process, const std::function<int()>& main_fn, int failure_status) {
  try {
    return main_fn();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", process, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: failed with a non-standard exception\n", process);
  }
  return failure_status;
}

}  // namespace frontel
