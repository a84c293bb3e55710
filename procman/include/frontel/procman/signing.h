#pragma once
// HMAC-SHA256 signatures (frontel's extension of procman; see
// procman/README.md). A keyed deputy publishes info_sig_t on PM_INFO_SIG
// before each PM_INFO, with its session nonce (random at every start); the
// sheriff publishes orders_sig_t on PM_ORDERS_SIG before each PM_ORDERS,
// signed with the session of the deputy it is for. Plain procman peers never
// subscribe to either channel.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace frontel::procman {

using Hmac = std::array<uint8_t, 32>;

/// Reads a key file: its bytes, without one trailing newline. Throws
/// std::runtime_error naming the file if it cannot be read, is not a regular
/// file, has any group/other permission bit (mode & 077: it must be readable
/// only by its owner, e.g. 0600), or holds fewer than 16 or more than 64 KiB.
std::vector<uint8_t> LoadKeyFile(const std::string& path);

Hmac HmacSha256(const std::vector<uint8_t>& key, const uint8_t* data, size_t size);

/// HMAC(key, "frontel-procman-orders" NUL || session (8 bytes, big-endian) ||
/// the encoded orders_t): what orders_sig_t.hmac holds.
Hmac SignOrders(const std::vector<uint8_t>& key, int64_t deputy_session, const uint8_t* orders, size_t size);
/// HMAC(key, "frontel-procman-info" NUL || session || the encoded deputy_info_t):
/// what info_sig_t.hmac holds. The tags keep one kind from passing as the other.
Hmac SignInfo(const std::vector<uint8_t>& key, int64_t deputy_session, const uint8_t* info, size_t size);

/// Constant-time comparison.
bool SameHmac(const uint8_t* a, const uint8_t* b);

}  // namespace frontel::procman
