#pragma once
// What every frontel program's main() needs: --help, a clean stop on
// SIGINT/SIGTERM and no exception escaping without saying what went wrong.

#include <functional>

namespace frontel {

/// Makes SIGINT and SIGTERM request a clean stop (StopRequested() turns
/// true) instead of ending the process at once.
void InstallStopSignals();

/// True once SIGINT or SIGTERM arrived after InstallStopSignals().
bool StopRequested();

/// Runs a program's main_fn with frontel's command-line conventions:
/// - `--help` or `-h` anywhere on the command line, or `help` as its first
///   word, prints `usage` on stdout and returns 0 before main_fn runs (so
///   nothing touches the bus);
/// - a UsageError escaping main_fn prints "<process>: <what>" and the usage
///   on stderr and returns 2;
/// - any other exception is printed as "<process>: <what>" on stderr and
///   returns failure_status.
int RunMain(const char* process, const char* usage, int argc, char** argv,
            const std::function<int()>& main_fn, int failure_status = 2);

}  // namespace frontel
