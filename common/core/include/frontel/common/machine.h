#pragma once
// One line naming the machine a figure was measured on (benchmarks, reports).

#include <string>

namespace frontel {

/// "<CPU model>, <n> hardware threads, load average <l>": the load says how
/// busy the shared machine was with other work when the measurement started.
std::string MachineDescription();

}  // namespace frontel
