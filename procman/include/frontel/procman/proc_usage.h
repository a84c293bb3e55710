#pragma once
// Reading /proc: a process's CPU ticks and memory, the host's CPU and memory,
// and a process's descendants (for stopping what a command has forked).
// Internal to the deputy; public only so that tests can reach it.

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace frontel::procman::internal {

struct ProcessUsage {
  uint64_t cpu_ticks = 0;  ///< utime + stime, clock ticks
  int64_t vsize_bytes = 0;
  int64_t rss_bytes = 0;
};
std::optional<ProcessUsage> ReadProcessUsage(pid_t pid);

/// The host's CPU time (all cores) in clock ticks, counted as procman does:
/// busy = user + nice + system, total = busy + idle (the first four fields
/// of /proc/stat's "cpu" line).
struct HostCpu {
  uint64_t busy = 0;
  uint64_t total = 0;
};
/// From the text of /proc/stat; nullopt without a "cpu " line of 4 numbers.
std::optional<HostCpu> ParseHostCpu(const std::string& proc_stat);
std::optional<HostCpu> ReadHostCpu();

/// procman's cpu_usage (and cpu_load): `used` ticks over the host's `total`
/// ticks of all cores in the same interval, so 0..1 where 1 is the whole
/// machine (one busy thread on a 4-core host is 0.25). 0 when the interval
/// is empty or the numbers are inconsistent (used > total), as procman does.
float CpuFraction(uint64_t used_before, uint64_t used_after, uint64_t total_before, uint64_t total_after);

struct HostMemory {
  int64_t total_bytes = 0, free_bytes = 0, swap_total_bytes = 0, swap_free_bytes = 0;
};
HostMemory ReadHostMemory();

struct Process {
  pid_t pid = 0;
  pid_t pgid = 0;  ///< its process group
};
/// Every live process below `pid` (children, grandchildren, ...), from the
/// ppid fields of /proc/PID/stat.
std::vector<Process> Descendants(pid_t pid);

}  // namespace frontel::procman::internal
