#pragma once
// Reflection of the LCM types, generated from their .lcm files by
// lcm_check_gen (lcmtypes/wire/README.md) into <package>/<type>_fields.hpp:
//
//   template <> struct Fields<pkg::type> {
//     static constexpr const char* kTypeName = "pkg.type";
//     template <class V> static void Visit(const pkg::type& m, V& v);  // v(name, member) per member, in order
//                                                                       // (boolean members as Boolean<T>)
//     static std::string JsonSchema();  // JSON Schema (draft 2020-12 subset) of the JSON form below
//   };
//
// The JSON form of a message (what a generic viewer shows): an object with one
// key per member in .lcm order; integers and floats as numbers (a NaN or
// infinite float as null), booleans, strings, fixed and variable arrays as
// arrays, nested types as objects, and a one-dimensional byte array as one
// base64 string. Nothing here depends on LCM or a JSON library.

#include <string>

namespace frontel::wire {

template <class Msg>
struct Fields;

/// A member declared `boolean` (lcm-gen stores it as int8_t): Visit passes
/// it wrapped, so a visitor can write true/false (also for arrays of them).
template <class T>
struct Boolean {
  const T& value;
};

}  // namespace frontel::wire
