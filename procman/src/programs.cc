#include "frontel/procman/options.h"

#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <string>

namespace frontel::procman {

void PrependOwnDirectoryToPath() {
  char self[PATH_MAX + 1] = {};
  const ssize_t n = readlink("/proc/self/exe", self, PATH_MAX);
  if (n <= 0) return;
  std::string dir(self, static_cast<size_t>(n));
  dir = dir.substr(0, dir.rfind('/'));
  const char* path = std::getenv("PATH");
  const std::string value = path != nullptr && *path != '\0' ? dir + ":" + path : dir;
  setenv("PATH", value.c_str(), 1);
}

}  // namespace frontel::procman
