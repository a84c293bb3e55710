#include "shepherd.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <initializer_list>

namespace frontel::procman::internal {
namespace {

// Everything below is async-signal-safe: syscalls and arithmetic on the stack.

void WriteAll(int fd, const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    p += n;
    size -= static_cast<size_t>(n);
  }
}

void CloseAllExcept(int a, int b) {
  const int lo = a < b ? a : b, hi = a < b ? b : a;
  if (lo > 3) close_range(3, static_cast<unsigned>(lo - 1), 0);
  if (hi > lo + 1) close_range(static_cast<unsigned>(lo + 1), static_cast<unsigned>(hi - 1), 0);
  close_range(static_cast<unsigned>(hi + 1), ~0U, 0);
}

// Parses decimal numbers separated by anything else from buf[0..size);
// calls fn for each. Returns how many.
template <class Fn>
int ForEachNumber(const char* buf, size_t size, Fn fn) {
  int count = 0;
  long value = -1;
  for (size_t i = 0; i <= size; ++i) {
    const bool digit = i < size && buf[i] >= '0' && buf[i] <= '9';
    if (digit) {
      value = (value < 0 ? 0 : value * 10) + (buf[i] - '0');
    } else if (value >= 0) {
      fn(static_cast<pid_t>(value));
      ++count;
      value = -1;
    }
  }
  return count;
}

// SIGKILLs every child of this process; returns how many it signalled.
// /proc/thread-self/children (CONFIG_PROC_CHILDREN) lists them directly;
// without it, every /proc/PID/stat is read for its ppid.
int KillChildren() {
  int killed = 0;
  const int fd = open("/proc/thread-self/children", O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    char buf[4096];
    // Only the first 4 KB: the caller loops until no child is left.
    const ssize_t n = read(fd, buf, sizeof buf);
    close(fd);
    if (n >= 0) {
      ForEachNumber(buf, static_cast<size_t>(n), [&](pid_t pid) {
        if (kill(pid, SIGKILL) == 0) ++killed;
      });
      return killed;
    }
  }
  const pid_t self = getpid();
  const int proc = open("/proc", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (proc < 0) return 0;
  alignas(8) char entries[8192];
  for (;;) {
    const long n = syscall(SYS_getdents64, proc, entries, sizeof entries);
    if (n <= 0) break;
    for (long offset = 0; offset < n;) {
      const auto* entry = reinterpret_cast<const struct dirent64*>(entries + offset);
      offset += entry->d_reclen;
      const char* name = entry->d_name;
      pid_t pid = 0;
      bool all_digits = name[0] != '\0';
      for (size_t i = 0; name[i] != '\0'; ++i) {
        all_digits = all_digits && name[i] >= '0' && name[i] <= '9' && i < 10;
        if (all_digits) pid = pid * 10 + (name[i] - '0');
      }
      if (!all_digits) continue;
      char path[64] = "/proc/";
      size_t len = 6;
      for (size_t i = 0; name[i] != '\0' && len < 40; ++i) path[len++] = name[i];
      memcpy(path + len, "/stat", 6);
      const int stat = open(path, O_RDONLY | O_CLOEXEC);
      if (stat < 0) continue;
      char buf[512];
      const ssize_t got = read(stat, buf, sizeof buf - 1);
      close(stat);
      if (got <= 0) continue;
      // "pid (comm) state ppid ...": comm may hold anything, so after the last ')'.
      ssize_t close_paren = got - 1;
      while (close_paren >= 0 && buf[close_paren] != ')') --close_paren;
      if (close_paren < 0 || close_paren + 4 >= got) continue;
      pid_t ppid = -1;
      int field = 0;
      ForEachNumber(buf + close_paren + 4, static_cast<size_t>(got - close_paren - 4), [&](pid_t v) {
        if (field++ == 0) ppid = v;
      });
      if (ppid == self && kill(pid, SIGKILL) == 0) ++killed;
    }
  }
  close(proc);
  return killed;
}

// Kills and reaps everything below this process: killing a child re-parents
// its own children here, so it goes round until no child is left.
void KillEverythingBelow() {
  for (;;) {
    while (waitpid(-1, nullptr, WNOHANG) > 0) {
    }
    if (KillChildren() > 0) {
      waitpid(-1, nullptr, 0);  // one of those: SIGKILL ends it, and its children come to us
      continue;
    }
    errno = 0;
    if (waitpid(-1, nullptr, WNOHANG) < 0 && errno == ECHILD) return;
    // A child not listed yet (being re-parented to us right now): look again shortly.
    const timespec pause{0, 5'000'000};
    nanosleep(&pause, nullptr);
  }
}

void DefaultSignals() {
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  for (int s = 1; s < NSIG; ++s) signal(s, SIG_DFL);
}

}  // namespace

void RunShepherd(const ShepherdPlan& plan) {
  DefaultSignals();
  // Signals meant for the deputy's terminal or the command are not for us:
  // the deputy stops the command itself, and SIGKILL still ends us.
  for (int s : {SIGINT, SIGQUIT, SIGHUP, SIGTERM, SIGTSTP, SIGTTIN, SIGTTOU, SIGPIPE}) signal(s, SIG_IGN);
  setpgid(0, 0);
  prctl(PR_SET_CHILD_SUBREAPER, 1);
  prctl(PR_SET_NAME, "pm-shepherd");
  CloseAllExcept(plan.pty_slave, plan.status_fd);

  const pid_t command = fork();
  if (command == 0) {
    DefaultSignals();
    // The command: a session leader with the pty as its controlling terminal.
    setsid();
    ioctl(plan.pty_slave, TIOCSCTTY, 0);
    dup2(plan.pty_slave, STDIN_FILENO);
    dup2(plan.pty_slave, STDOUT_FILENO);
    dup2(plan.pty_slave, STDERR_FILENO);
    close_range(3, ~0U, 0);
    execvpe(plan.argv[0], plan.argv, plan.envp);
    const int err = errno;
    WriteAll(STDOUT_FILENO, plan.exec_failed, plan.exec_failed_size);
    const char* reason = strerror(err);
    WriteAll(STDOUT_FILENO, reason, strlen(reason));
    WriteAll(STDOUT_FILENO, "\n", 1);
    _exit(127);
  }
  close(plan.pty_slave);
  const int32_t pid_message = command > 0 ? command : -errno;
  WriteAll(plan.status_fd, &pid_message, sizeof pid_message);
  if (command < 0) _exit(127);

  int32_t status = 0;
  for (;;) {
    int s = 0;
    const pid_t ended = waitpid(-1, &s, 0);
    if (ended == command) {
      status = s;
      break;
    }
    if (ended < 0 && errno != EINTR) break;  // cannot happen: the command is our child
  }
  KillEverythingBelow();
  WriteAll(plan.status_fd, &status, sizeof status);
  _exit(0);
}

}  // namespace frontel::procman::internal
