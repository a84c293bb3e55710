#include "frontel/procman/signing.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace frontel::procman {

std::vector<uint8_t> LoadKeyFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("key file " + path + ": cannot open");
  std::vector<uint8_t> key((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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

bool SameHmac(const uint8_t* a, const uint8_t* b) { return CRYPTO_memcmp(a, b, sizeof(Hmac)) == 0; }

}  // namespace frontel::procman
