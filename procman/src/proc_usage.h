#pragma once
// Reading /proc: a process's CPU ticks and memory, the host's CPU and memory,
// and a process's descendants (for stopping what a command has forked).

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace frontel::procman::internal {

struct ProcessUsage {
  uint64_t cpu_ticks = 0;  ///< utime + stime, clock ticks
  int64_t vsize_bytes = 0;
  int64_t rss_bytes = 0;
};
std::optional<ProcessUsage> ReadProcessUsage(pid_t pid);

struct HostCpu {
  uint64_t busy = 0;
  uint64_t total = 0;
};
std::optional<HostCpu> ReadHostCpu();

struct HostMemory {
  int64_t total_bytes = 0, free_bytes = 0, swap_total_bytes = 0, swap_free_bytes = 0;
};
HostMemory ReadHostMemory();

/// Every live process below `pid` (children, grandchildren, ...).
std::vector<pid_t> Descendants(pid_t pid);

}  // namespace frontel::procman::internal
