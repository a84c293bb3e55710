#include "frontel/common/durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace frontel {
namespace {

std::runtime_error Failure(const std::string& what, const std::string& path) {
  return std::runtime_error(what + " " + path + ": " + std::strerror(errno));
}

}  // namespace

void WriteAll(int fd, const void* bytes, size_t size, const std::string& path) {
  const auto* data = static_cast<const uint8_t*>(bytes);
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Failure("cannot write", path);
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
}

bool SyncFolderOf(const std::string& path) {
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const int dir_fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) return false;
  const bool synced = ::fsync(dir_fd) == 0;
  ::close(dir_fd);
  return synced;
}

void WriteFileDurably(const std::string& path, const std::vector<ByteSpan>& parts) {
  const std::string temp = path + ".tmp";
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Failure("cannot create", temp);
  try {
    for (const ByteSpan& part : parts) WriteAll(fd, part.data, part.size, temp);
    if (::fsync(fd) != 0) throw Failure("cannot fsync", temp);
  } catch (...) {
    ::close(fd);
    ::unlink(temp.c_str());
    throw;
  }
  ::close(fd);
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const std::runtime_error why = Failure("cannot rename onto", path);
    ::unlink(temp.c_str());
    throw why;
  }
  SyncFolderOf(path);  // best effort, as before: the file itself is whole either way
}

}  // namespace frontel
