#pragma once
// Any LCM message of frontel's types (packages frontel and procman_lcm) as
// JSON, through the generated reflection (frontel/wire/fields.h): the type is
// found by the message's fingerprint, the bytes pass the type's bounded
// pre-decode check (the bus guard's, frontel/wire/wire_check.h) before LCM
// decodes them, and every member becomes a JSON key.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace frontel::foxglove {

struct LcmJsonType {
  std::string name;    ///< "frontel.heartbeat_t"
  std::string schema;  ///< JSON Schema of the JSON form
  /// Decodes a whole message (fingerprint included) into json; false with
  /// *why set when the bytes do not decode as this type.
  bool (*to_json)(const uint8_t* data, size_t size, nlohmann::json* out, std::string* why);
};

/// The type of an encoded message by its fingerprint; nullptr when none of
/// frontel's types has it (or fewer than 8 bytes).
const LcmJsonType* FindLcmType(const uint8_t* data, size_t size);
/// Every type known, for tests.
size_t NumLcmTypes();

}  // namespace frontel::foxglove
