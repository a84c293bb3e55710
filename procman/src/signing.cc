#include "frontel/procman/signing.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace frontel::procman {
namespace {

constexpr size_t kMaxKeyBytes = 1 << 16;  // a key, not a file read by mistake

}  // namespace

std::vector<uint8_t> LoadKeyFile(const std::string& path) {
  // The mode is checked on the opened file, so it is the file that is read.
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("key file " + path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    close(fd);
    throw std::runtime_error("key file " + path + ": not a regular file");
  }
  if ((st.st_mode & 077) != 0) {
    close(fd);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw std::runtime_error("key file " + path + ": mode " + mode +
                             " lets group or others read or change it; chmod 600 " + path);
  }
  std::vector<uint8_t> key;
  uint8_t buffer[4096];
  for (;;) {
    const ssize_t n = read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      close(fd);
      throw std::runtime_error("key file " + path + ": cannot read: " + std::strerror(err));
    }
    if (n == 0) break;
    key.insert(key.end(), buffer, buffer + n);
    if (key.size() > kMaxKeyBytes) {
      close(fd);
      throw std::runtime_error("key file " + path + ": longer than " + std::to_string(kMaxKeyBytes) +
                               " bytes");
    }
  }
  close(fd);
  if (!key.empty() && key.back() == '\n') key.pop_back();
  if (key.size() < 16) {
    throw std::runtime_error("key file " + path + ": " + std::to_string(key.size()) +
                             " bytes, need at least 16 (e.g. head -c 32 /dev/urandom | base64 > FILE)");
  }
  return key;
}

Hmac HmacSha256(const std::vector<uint8_t>& key, const uint8_t* data, size_t size) {
  Hmac out{};
  unsigned int length = 0;
  if (HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), data, size, out.data(), &length) ==
          nullptr ||
      length != out.size()) {
    throw std::runtime_error("HMAC-SHA256 failed");
  }
  return out;
}

namespace {

Hmac SignTagged(const char* tag, const std::vector<uint8_t>& key, int64_t session, const uint8_t* data,
                size_t size) {
  std::vector<uint8_t> message(tag, tag + std::strlen(tag) + 1);  // the NUL ends the tag
  for (int shift = 56; shift >= 0; shift -= 8) {
    message.push_back(static_cast<uint8_t>(static_cast<uint64_t>(session) >> shift));
  }
  message.insert(message.end(), data, data + size);
  return HmacSha256(key, message.data(), message.size());
}

}  // namespace

Hmac SignOrders(const std::vector<uint8_t>& key, int64_t deputy_session, const uint8_t* orders, size_t size) {
  return SignTagged("frontel-procman-orders", key, deputy_session, orders, size);
}

Hmac SignInfo(const std::vector<uint8_t>& key, int64_t deputy_session, const uint8_t* info, size_t size) {
  return SignTagged("frontel-procman-info", key, deputy_session, info, size);
}

bool SameHmac(const uint8_t* a, const uint8_t* b) { return CRYPTO_memcmp(a, b, sizeof(Hmac)) == 0; }

}  // namespace frontel::procman
