#include "frontel/common/process.h"

#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>

#include "frontel/common/cli.h"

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

int RunMain(const char* process, const char* usage, int argc, char** argv,
            const std::function<int()>& main_fn, int failure_status) {
  bool help = argc > 1 && std::strcmp(argv[1], "help") == 0;
  for (int i = 1; i < argc; ++i)
    help = help || !std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h");
  if (help) {
    std::fputs(usage, stdout);
    return 0;
  }
  try {
    return main_fn();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s\n%s", process, e.what(), usage);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", process, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: failed with a non-standard exception\n", process);
  }
  return failure_status;
}

}  // namespace frontel
