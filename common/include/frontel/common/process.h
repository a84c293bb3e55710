#pragma once
// What every frontel program's main() needs: a clean stop on SIGINT/SIGTERM
// and no exception escaping without saying what went wrong.

#include <functional>

namespace frontel {

/// Makes SIGINT and SIGTERM request a clean stop (StopRequested() turns
/// true) instead of ending the process at once.
void InstallStopSignals();

/// True once SIGINT or SIGTERM arrived after InstallStopSignals().
bool StopRequested();

/// Runs main_fn; an exception escaping it is printed as "<process>: <what>"
/// on stderr and gives failure_status.
int RunMain(const char* process, const std::function<int()>& main_fn, int failure_status = 2);

}  // namespace frontel
