// The procman_lcm fingerprints. The field layouts below are written again from
// issue 3 (procman's protocol), independently of lcmtypes/procman_lcm/*.lcm,
// and hashed with LCM's fingerprint algorithm as its type specification
// defines it (lcm-gen, lcmgen.c): per struct a base hash over each member's
// name, its type name if primitive, and its dimensions; then the fingerprint
// adds the fingerprints of the member structs and rotates left by one. Both
// the computed values and the generated getHash() must equal the numbers
// written down here, so a changed .lcm file (or a broken lcm-gen) fails.

#include <gtest/gtest.h>

#include <cctype>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "frontel/pose_t.hpp"
#include "procman_lcm/cmd_desired_t.hpp"
#include "procman_lcm/cmd_status_t.hpp"
#include "procman_lcm/cmd_t.hpp"
#include "procman_lcm/deputy_info_t.hpp"
#include "procman_lcm/discovery_t.hpp"
#include "procman_lcm/orders_t.hpp"
#include "procman_lcm/output_t.hpp"

namespace {

struct Member {
  std::string type;
  std::string name;
  std::string dimension;  // "" for a scalar, else a 1-D array's size: a number or the length member
};

// Issue 3, "Field layouts, which fix the LCM fingerprints".
const std::map<std::string, std::vector<Member>>& Spec() {
  static const std::map<std::string, std::vector<Member>> spec = {
      {"cmd_t",
       {{"string", "command_id", ""},
        {"string", "exec_str", ""},
        {"string", "group", ""},
        {"boolean", "auto_respawn", ""},
        {"int8_t", "stop_signal", ""},
        {"float", "stop_time_allowed", ""}}},
      {"cmd_desired_t",
       {{"cmd_t", "cmd", ""}, {"int32_t", "desired_runid", ""}, {"boolean", "force_quit", ""}}},
      {"cmd_status_t",
       {{"cmd_t", "cmd", ""},
        {"int32_t", "pid", ""},
        {"int32_t", "actual_runid", ""},
        {"int32_t", "exit_code", ""},
        {"float", "cpu_usage", ""},
        {"int64_t", "mem_vsize_bytes", ""},
        {"int64_t", "mem_rss_bytes", ""}}},
      {"deputy_info_t",
       {{"int64_t", "utime", ""},
        {"string", "deputy_id", ""},
        {"float", "cpu_load", ""},
        {"int64_t", "phys_mem_total_bytes", ""},
        {"int64_t", "phys_mem_free_bytes", ""},
        {"int64_t", "swap_total_bytes", ""},
        {"int64_t", "swap_free_bytes", ""},
        {"int32_t", "ncmds", ""},
        {"cmd_status_t", "cmds", "ncmds"}}},
      {"orders_t",
       {{"int64_t", "utime", ""},
        {"string", "deputy_id", ""},
        {"string", "sheriff_id", ""},
        {"int32_t", "ncmds", ""},
        {"cmd_desired_t", "cmds", "ncmds"}}},
      {"discovery_t", {{"int64_t", "utime", ""}, {"string", "transmitter_id", ""}, {"int64_t", "nonce", ""}}},
      {"output_t",
       {{"int64_t", "utime", ""},
        {"string", "deputy_id", ""},
        {"int16_t", "num_commands", ""},
        {"string", "command_ids", "num_commands"},
        {"string", "text", "num_commands"}}},
  };
  return spec;
}

bool IsPrimitive(const std::string& type) {
  static const std::set<std::string> primitives = {"int8_t", "int16_t", "int32_t", "int64_t", "byte",
                                                   "float",  "double",  "string",  "boolean"};
  return primitives.count(type) > 0;
}

// v = ((v << 8) ^ (v >> 55)) + c, with LCM's signed 64-bit v (arithmetic >>) and signed char c.
int64_t HashUpdate(int64_t v, char c) {
  const uint64_t shifted = static_cast<uint64_t>(v) << 8;
  return static_cast<int64_t>((shifted ^ static_cast<uint64_t>(v >> 55)) +
                              static_cast<uint64_t>(static_cast<int64_t>(c)));
}

int64_t HashString(int64_t v, const std::string& s) {
  v = HashUpdate(v, static_cast<char>(s.size()));
  for (char c : s) v = HashUpdate(v, c);
  return v;
}

constexpr char kLcmConstantDimension = 0;  // lcm_dimension_mode_t: LCM_CONST = 0, LCM_VAR = 1
constexpr char kLcmVariableDimension = 1;

uint64_t BaseHash(const std::vector<Member>& members) {
  int64_t v = 0x12345678;  // the struct's own name is deliberately not hashed
  for (const Member& m : members) {
    v = HashString(v, m.name);
    if (IsPrimitive(m.type)) v = HashString(v, m.type);
    if (m.dimension.empty()) {
      v = HashUpdate(v, 0);  // number of dimensions
    } else {
      v = HashUpdate(v, 1);
      const bool constant = std::isdigit(static_cast<unsigned char>(m.dimension[0])) != 0;
      v = HashUpdate(v, constant ? kLcmConstantDimension : kLcmVariableDimension);
      v = HashString(v, m.dimension);
    }
  }
  return static_cast<uint64_t>(v);
}
uint64_t BaseHash(const std::string& type) { return BaseHash(Spec().at(type)); }

// The recursive fingerprint of the generated _computeHash: a struct already on
// the path contributes 0 (recursive types).
uint64_t Fingerprint(const std::string& type, std::vector<std::string> path = {}) {
  for (const auto& p : path) {
    if (p == type) return 0;
  }
  path.push_back(type);
  uint64_t hash = BaseHash(type);
  for (const Member& m : Spec().at(type)) {
    if (!IsPrimitive(m.type)) hash += Fingerprint(m.type, path);
  }
  return (hash << 1) + ((hash >> 63) & 1);
}

// The fingerprints of the layouts above, written down once (computed by the
// algorithm above and equal to lcm-gen 1.3.1's generated getHash()).
const std::map<std::string, uint64_t> kExpected = {
    {"cmd_t", 0x2277f449a855d330ULL},        {"cmd_desired_t", 0xb2a6c7a09ba54539ULL},
    {"cmd_status_t", 0xa8e0208786cf86e3ULL}, {"deputy_info_t", 0x8876aeb040efd01fULL},
    {"orders_t", 0xd343f45b171ab855ULL},     {"discovery_t", 0xb1c83182bed74b95ULL},
    {"output_t", 0x8efa5caf5da01eb3ULL},
};

template <class T>
uint64_t Generated() {
  return static_cast<uint64_t>(T::getHash());
}

const std::map<std::string, uint64_t>& GeneratedHashes() {
  static const std::map<std::string, uint64_t> hashes = {
      {"cmd_t", Generated<procman_lcm::cmd_t>()},
      {"cmd_desired_t", Generated<procman_lcm::cmd_desired_t>()},
      {"cmd_status_t", Generated<procman_lcm::cmd_status_t>()},
      {"deputy_info_t", Generated<procman_lcm::deputy_info_t>()},
      {"orders_t", Generated<procman_lcm::orders_t>()},
      {"discovery_t", Generated<procman_lcm::discovery_t>()},
      {"output_t", Generated<procman_lcm::output_t>()},
  };
  return hashes;
}

TEST(ProcmanFingerprint, AlgorithmReproducesAnotherGeneratedTypeWithFixedArrays) {
  // frontel::pose_t { double position[3]; double orientation[4]; } (lcmtypes/pose_t.lcm)
  // checks the constant-dimension branch that the procman types do not use.
  const uint64_t base = BaseHash({{"double", "position", "3"}, {"double", "orientation", "4"}});
  EXPECT_EQ((base << 1) + ((base >> 63) & 1), static_cast<uint64_t>(frontel::pose_t::getHash()));
}

TEST(ProcmanFingerprint, ALayoutChangeChangesTheFingerprint) {
  std::vector<Member> changed = Spec().at("discovery_t");
  std::swap(changed[1].name, changed[2].name);
  EXPECT_NE(BaseHash(changed), BaseHash("discovery_t"));
  changed = Spec().at("discovery_t");
  changed[2].type = "int32_t";
  EXPECT_NE(BaseHash(changed), BaseHash("discovery_t"));
}

TEST(ProcmanFingerprint, GeneratedCodeEqualsTheSpec) {
  for (const auto& [type, members] : Spec()) {
    SCOPED_TRACE(type);
    EXPECT_EQ(GeneratedHashes().at(type), Fingerprint(type))
        << std::hex << "generated 0x" << GeneratedHashes().at(type) << ", spec 0x" << Fingerprint(type);
  }
}

TEST(ProcmanFingerprint, WrittenDownValuesHold) {
  for (const auto& [type, expected] : kExpected) {
    SCOPED_TRACE(type);
    EXPECT_EQ(Fingerprint(type), expected) << std::hex << "computed 0x" << Fingerprint(type);
    EXPECT_EQ(GeneratedHashes().at(type), expected)
        << std::hex << "generated 0x" << GeneratedHashes().at(type);
  }
}

}  // namespace
