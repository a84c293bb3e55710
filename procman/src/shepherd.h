#pragma once
// The shepherd: one small process per running command, between the deputy
// and the command, so that nothing a command starts can escape a stop.
//
//   deputy ── shepherd (child subreaper, own process group, ignores INT/TERM/HUP...)
//                └── command (session leader on its pty, its own process group)
//                      └── ... anything, including `setsid` + double fork daemons
//
// A process that daemonises leaves the command's session and process group,
// and its parent exits, so it is re-parented: to the nearest child subreaper
// above it, which is the shepherd. Every process of the command therefore
// stays below the shepherd in the ppid tree, where the deputy's stop finds
// it (internal::Descendants). When the command's main process ends, the
// shepherd SIGKILLs whatever is left below it, then reports the main
// process's wait status to the deputy and exits.
//
// RunShepherd runs in the child of fork() of a possibly multi-threaded
// program: it uses only async-signal-safe calls (no allocation).

#include <sys/types.h>

namespace frontel::procman::internal {

/// What RunShepherd needs, all prepared before fork().
struct ShepherdPlan {
  int pty_slave = -1;  ///< becomes the command's controlling terminal and stdio
  int status_fd = -1;  ///< write end of a pipe to the deputy (see below)
  char* const* argv = nullptr;
  char* const* envp = nullptr;
  const char* exec_failed = "";  ///< written to the pty before the reason when exec fails
  size_t exec_failed_size = 0;
};

/// Never returns. On status_fd it writes two int32 in host order: the
/// command's pid (or -errno if fork failed), then the command's raw wait
/// status once it has ended and everything below the shepherd is gone.
[[noreturn]] void RunShepherd(const ShepherdPlan& plan);

}  // namespace frontel::procman::internal
