#include "services/foxglove/service/lcm_json.h"

#include <cmath>
#include <map>
#include <tuple>
#include <type_traits>
#include <vector>

#include "frontel/fields_all.hpp"
#include "frontel/foxglove/websocket.h"
#include "frontel/wire/wire_check.h"
#include "procman_lcm/fields_all.hpp"

namespace frontel::foxglove {
namespace {

using nlohmann::json;

template <class T>
json ToJson(const T& v);

struct ObjectWriter {
  json* out;
  template <class T>
  void operator()(const char* name, const T& value) {
    (*out)[name] = ToJson(value);
  }
};

template <class T, class = void>
struct IsReflected : std::false_type {};
template <class T>
struct IsReflected<T, std::void_t<decltype(wire::Fields<T>::kTypeName)>> : std::true_type {};

template <class T>
struct IsBoolean : std::false_type {};
template <class T>
struct IsBoolean<wire::Boolean<T>> : std::true_type {};

template <class T>
json ToJson(const T& v) {
  if constexpr (IsBoolean<T>::value) {
    using Inner = std::remove_cv_t<std::remove_reference_t<decltype(v.value)>>;
    if constexpr (std::is_arithmetic_v<Inner>) {
      return v.value != 0;
    } else {
      json a = json::array();
      for (const auto& x : v.value)
        a.push_back(ToJson(wire::Boolean<std::remove_cv_t<std::remove_reference_t<decltype(x)>>>{x}));
      return a;
    }
  } else if constexpr (std::is_same_v<T, bool>) {
    return v;
  } else if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(v) ? json(v) : json(nullptr);  // JSON has no NaN or infinity
  } else if constexpr (std::is_integral_v<T>) {
    return static_cast<int64_t>(v);  // int8_t as a number, never a character
  } else if constexpr (std::is_same_v<T, std::string>) {
    return v;
  } else if constexpr (std::is_array_v<T>) {
    json a = json::array();
    for (const auto& x : v) a.push_back(ToJson(x));
    return a;
  } else if constexpr (std::is_same_v<T, std::vector<uint8_t>>) {
    return Base64Encode(v.data(), v.size());
  } else if constexpr (IsReflected<T>::value) {
    json o = json::object();
    ObjectWriter w{&o};
    wire::Fields<T>::Visit(v, w);
    return o;
  } else {
    json a = json::array();
    for (const auto& x : v) a.push_back(ToJson(x));
    return a;
  }
}

template <class Msg>
bool Decode(const uint8_t* data, size_t size, json* out, std::string* why) {
  if (!wire::CheckEncoded<Msg>(data, size, why)) return false;
  Msg msg{};
  int used = -1;
  try {
    used = msg.decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
  if (used != static_cast<int>(size)) {
    *why = "truncated or trailing bytes";
    return false;
  }
  *out = ToJson(msg);
  return true;
}

using Registry = std::map<uint64_t, LcmJsonType>;

template <class Tuple, size_t... I>
void AddAll(Registry& r, std::index_sequence<I...>) {
  (
      [&] {
        using Msg = std::tuple_element_t<I, Tuple>;
        r[static_cast<uint64_t>(Msg::getHash())] =
            LcmJsonType{wire::Fields<Msg>::kTypeName, wire::Fields<Msg>::JsonSchema(), &Decode<Msg>};
      }(),
      ...);
}

const Registry& Types() {
  static const Registry registry = [] {
    Registry r;
    AddAll<wire::frontel_types>(r, std::make_index_sequence<std::tuple_size_v<wire::frontel_types>>());
    AddAll<wire::procman_lcm_types>(r,
                                    std::make_index_sequence<std::tuple_size_v<wire::procman_lcm_types>>());
    return r;
  }();
  return registry;
}

}  // namespace

const LcmJsonType* FindLcmType(const uint8_t* data, size_t size) {
  if (size < 8) return nullptr;
  uint64_t hash = 0;
  for (int i = 0; i < 8; ++i) hash = (hash << 8) | data[i];  // LCM writes the fingerprint big-endian
  auto it = Types().find(hash);
  return it == Types().end() ? nullptr : &it->second;
}

size_t NumLcmTypes() { return Types().size(); }

}  // namespace frontel::foxglove
