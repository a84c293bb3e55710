#include "frontel/procman/proc_usage.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace frontel::procman::internal {
namespace {

// The fields after "pid (comm)" of /proc/PID/stat; comm may hold spaces and ')'.
std::optional<std::vector<std::string>> StatFields(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return std::nullopt;
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(line.substr(close + 1));
  std::vector<std::string> fields;  // fields[0] is field 3 (state)
  for (std::string f; rest >> f;) fields.push_back(f);
  return fields;
}

}  // namespace

std::optional<ProcessUsage> ReadProcessUsage(pid_t pid) {
  const auto fields = StatFields(pid);
  if (!fields || fields->size() < 22) return std::nullopt;
  try {
    ProcessUsage usage;
    usage.cpu_ticks =
        std::stoull((*fields)[11]) + std::stoull((*fields)[12]);          // utime, stime (fields 14, 15)
    usage.vsize_bytes = std::stoll((*fields)[20]);                        // field 23
    usage.rss_bytes = std::stoll((*fields)[21]) * sysconf(_SC_PAGESIZE);  // field 24, pages
    return usage;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::optional<HostCpu> ParseHostCpu(const std::string& proc_stat) {
  std::istringstream lines(proc_stat);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("cpu ", 0) != 0) continue;
    std::istringstream fields(line.substr(4));
    uint64_t user = 0, nice = 0, system = 0, idle = 0;
    if (!(fields >> user >> nice >> system >> idle)) return std::nullopt;
    HostCpu host;
    host.busy = user + nice + system;
    host.total = host.busy + idle;
    return host;
  }
  return std::nullopt;
}

std::optional<HostCpu> ReadHostCpu() {
  std::ifstream in("/proc/stat");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseHostCpu(text.str());
}

float CpuFraction(uint64_t used_before, uint64_t used_after, uint64_t total_before, uint64_t total_after) {
  if (used_after < used_before || total_after <= total_before) return 0;
  const uint64_t used = used_after - used_before, total = total_after - total_before;
  if (used > total) return 0;
  return static_cast<float>(static_cast<double>(used) / static_cast<double>(total));
}

HostMemory ReadHostMemory() {
  std::ifstream in("/proc/meminfo");
  HostMemory memory;
  std::string key;
  int64_t kb = 0;
  std::string unit;
  while (in >> key >> kb) {
    std::getline(in, unit);
    if (key == "MemTotal:") memory.total_bytes = kb * 1024;
    if (key == "MemAvailable:") memory.free_bytes = kb * 1024;
    if (key == "SwapTotal:") memory.swap_total_bytes = kb * 1024;
    if (key == "SwapFree:") memory.swap_free_bytes = kb * 1024;
  }
  return memory;
}

std::vector<Process> Descendants(pid_t root) {
  std::multimap<pid_t, Process> children;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(name));
    const auto fields = StatFields(pid);
    if (!fields || fields->size() < 3) continue;
    try {
      // fields 4 and 5: ppid, pgrp
      const Process process{pid, static_cast<pid_t>(std::stol((*fields)[2]))};
      children.emplace(static_cast<pid_t>(std::stol((*fields)[1])), process);
    } catch (const std::exception&) {
    }
  }
  std::vector<Process> found;
  std::vector<pid_t> frontier{root};
  while (!frontier.empty()) {
    const pid_t parent = frontier.back();
    frontier.pop_back();
    auto [begin, end] = children.equal_range(parent);
    for (auto it = begin; it != end; ++it) {
      found.push_back(it->second);
      frontier.push_back(it->second.pid);
    }
  }
  return found;
}

}  // namespace frontel::procman::internal
