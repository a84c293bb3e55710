#pragma once
// HMAC-SHA256 signatures over orders (frontel's extension of procman; see
// procman/README.md): the sheriff publishes orders_sig_t on PM_ORDERS_SIG
// with the HMAC of the exact bytes of the orders_t it then publishes on
// PM_ORDERS. A plain procman deputy never subscribes to PM_ORDERS_SIG.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace frontel::procman {

using Hmac = std::array<uint8_t, 32>;

/// Reads a key file: its bytes, without one trailing newline. Throws
/// std::runtime_error if it cannot be read or holds fewer than 16 bytes.
std::vector<uint8_t> LoadKeyFile(const std::string& path);

Hmac HmacSha256(const std::vector<uint8_t>& key, const uint8_t* data, size_t size);

/// Constant-time comparison.
bool SameHmac(const uint8_t* a, const uint8_t* b);

}  // namespace frontel::procman
