#include "frontel/common/request_id.h"

#include <random>

#include "frontel/common/time.h"

namespace frontel {

int64_t NewRequestId() {
  thread_local std::mt19937_64 generator([] {
    std::random_device device;
    return (static_cast<uint64_t>(device()) << 32) ^ device() ^ static_cast<uint64_t>(NowUtime());
  }());
  int64_t id = 0;
  while (id == 0) id = static_cast<int64_t>(generator() >> 1);  // positive; 0 means "none" in our types
  return id;
}

}  // namespace frontel
