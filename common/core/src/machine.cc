#include "frontel/common/machine.h"

#include <fstream>
#include <sstream>
#include <thread>

namespace frontel {

std::string MachineDescription() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  std::ifstream loadavg("/proc/loadavg");
  std::string load = "?";
  loadavg >> load;
  std::ostringstream out;
  out << model << ", " << std::thread::hardware_concurrency() << " hardware threads, load average " << load;
  return out.str();
}

}  // namespace frontel
