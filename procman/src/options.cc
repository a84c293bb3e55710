#include "frontel/procman/options.h"

#include "frontel/procman/sheriff_config.h"

namespace frontel::procman {

std::set<std::string> LoadAllowList(const std::string& process_set_file) {
  std::set<std::string> allowed;
  for (const auto& command : SheriffConfig::LoadFile(process_set_file).commands) allowed.insert(command.exec);
  return allowed;
}

}  // namespace frontel::procman
