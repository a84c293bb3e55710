// exec strings (shell-like splitting, NAME=VALUE, ${VAR}), the process-set
// file format with its error messages, HMAC-SHA256, and every shipped
// config/procman/*.cfg.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "frontel/procman/exec_string.h"
#include "frontel/procman/options.h"
#include "frontel/procman/sheriff_config.h"
#include "frontel/procman/signing.h"
#include "support/test_support.h"

namespace frontel::procman {
namespace {

EnvLookup FakeEnv(std::map<std::string, std::string> vars) {
  return [vars](const std::string& name) -> std::optional<std::string> {
    auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

using Strings = std::vector<std::string>;

TEST(ExecString, SplitsLikeAShell) {
  const auto env = FakeEnv({{"HOME", "/home/me"}, {"N", "3"}});
  EXPECT_EQ(ParseExecString("  sleep   10 ", env).argv, (Strings{"sleep", "10"}));
  EXPECT_EQ(ParseExecString("sh -c 'echo $HOME; exit 2'", env).argv,
            (Strings{"sh", "-c", "echo $HOME; exit 2"}));
  EXPECT_EQ(ParseExecString("echo \"a b\" c\\ d \"q\\\"x\"", env).argv,
            (Strings{"echo", "a b", "c d", "q\"x"}));
  EXPECT_EQ(ParseExecString("ls ${HOME}/x $N \"$HOME\" '${HOME}' $UNSET.", env).argv,
            (Strings{"ls", "/home/me/x", "3", "/home/me", "${HOME}", "."}));
  EXPECT_EQ(ParseExecString("echo a''b \"\"", env).argv, (Strings{"echo", "ab", ""}));
  EXPECT_EQ(ParseExecString("echo $ 5$", env).argv, (Strings{"echo", "$", "5$"}));
}

TEST(ExecString, LeadingAssignmentsSetTheEnvironment) {
  const auto env = FakeEnv({{"HOME", "/h"}});
  const ExecCommand c = ParseExecString("A=1 B_2=\"x y\" C=${HOME}/c prog D=4 --e=5", env);
  EXPECT_EQ(c.environment,
            (std::vector<std::pair<std::string, std::string>>{{"A", "1"}, {"B_2", "x y"}, {"C", "/h/c"}}));
  EXPECT_EQ(c.argv, (Strings{"prog", "D=4", "--e=5"}));
  // Not assignments: a quoted name, a name that is not one, a leading '='.
  EXPECT_EQ(ParseExecString("'A'=1 x", env).argv, (Strings{"A=1", "x"}));
  EXPECT_EQ(ParseExecString("1A=1 x", env).argv, (Strings{"1A=1", "x"}));
  EXPECT_EQ(ParseExecString("=1 x", env).argv, (Strings{"=1", "x"}));
}

TEST(ExecString, BadInputNamesTheProblemAndColumn) {
  const auto env = FakeEnv({});
  auto message = [&](const std::string& s) {
    try {
      ParseExecString(s, env);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("echo 'abc").find("column 6: unterminated single quote"), std::string::npos)
      << message("echo 'abc");
  EXPECT_NE(message("echo \"abc").find("unterminated double quote"), std::string::npos);
  EXPECT_NE(message("echo abc\\").find("trailing backslash"), std::string::npos);
  EXPECT_NE(message("echo ${A").find("unterminated ${"), std::string::npos);
  EXPECT_NE(message("echo ${1x}").find("bad variable name"), std::string::npos);
  EXPECT_NE(message("").find("no program"), std::string::npos);
  EXPECT_NE(message("A=1 B=2").find("no program"), std::string::npos);
}

constexpr char kProcessSet[] = R"(
# a comment
cmd "solo" { exec = "sleep 100"; deputy = "alpha"; }
group "perception" {
  cmd "tsdf" { exec = "frontel-tsdf --x \"y z\""; host = "beta"; auto_respawn = "true";
               stop_signal = 15; stop_time_allowed = 2.5; }
  group "scoring" {
    cmd "scorer" { exec = "frontel-scorer"; deputy = "beta"; }
  }
}
cmd "other" { exec = "true"; deputy = "alpha"; group = "tools"; }
script "up" {
  start cmd "solo" wait "running";
  start group "perception";
  wait ms 1000;
  wait cmd "tsdf" status "running";
  stop group "perception/scoring" wait "stopped";
  restart cmd "solo";
  run_script "down";
}
script "down" { stop everything wait "stopped"; }
)";

TEST(SheriffConfig, ParsesCommandsGroupsAndScripts) {
  const SheriffConfig c = SheriffConfig::Parse(kProcessSet, "test.cfg");
  ASSERT_EQ(c.commands.size(), 4u);
  EXPECT_EQ(c.commands[0].id, "solo");
  EXPECT_EQ(c.commands[0].deputy, "alpha");
  EXPECT_FALSE(c.commands[0].auto_respawn);
  EXPECT_EQ(c.commands[0].line, 3);
  const CommandConfig& tsdf = *c.FindCommand("tsdf");
  EXPECT_EQ(tsdf.exec, "frontel-tsdf --x \"y z\"");
  EXPECT_EQ(tsdf.deputy, "beta");
  EXPECT_EQ(tsdf.group, "perception");
  EXPECT_TRUE(tsdf.auto_respawn);
  EXPECT_EQ(tsdf.stop_signal, 15);
  EXPECT_DOUBLE_EQ(tsdf.stop_time_allowed_s, 2.5);
  EXPECT_EQ(c.FindCommand("scorer")->group, "perception/scoring");
  EXPECT_EQ(c.FindCommand("other")->group, "tools");
  EXPECT_EQ(c.CommandsInGroup("perception").size(), 2u);
  EXPECT_EQ(c.CommandsInGroup("perception/scoring").size(), 1u);
  EXPECT_TRUE(c.CommandsInGroup("percept").empty());  // a prefix of a name is not a group

  const auto& up = c.scripts.at("up").actions;
  ASSERT_EQ(up.size(), 7u);
  EXPECT_EQ(up[0].kind, ScriptAction::Kind::kStart);
  EXPECT_EQ(up[0].target, ScriptAction::Target::kCommand);
  EXPECT_EQ(up[0].wait_status, "running");
  EXPECT_EQ(up[1].target, ScriptAction::Target::kGroup);
  EXPECT_EQ(up[1].wait_status, "");
  EXPECT_EQ(up[2].kind, ScriptAction::Kind::kWaitMs);
  EXPECT_EQ(up[2].wait_ms, 1000);
  EXPECT_EQ(up[3].kind, ScriptAction::Kind::kWaitStatus);
  EXPECT_EQ(up[3].name, "tsdf");
  EXPECT_EQ(up[4].kind, ScriptAction::Kind::kStop);
  EXPECT_EQ(up[4].wait_status, "stopped");
  EXPECT_EQ(up[5].kind, ScriptAction::Kind::kRestart);
  EXPECT_EQ(up[6].kind, ScriptAction::Kind::kRunScript);
  EXPECT_EQ(c.scripts.at("down").actions[0].target, ScriptAction::Target::kEverything);
}

std::string ParseError(const std::string& text) {
  try {
    SheriffConfig::Parse(text, "bad.cfg");
  } catch (const ConfigSyntaxError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SheriffConfig, ErrorsNameFileLineAndProblem) {
  const std::map<std::string, std::string> cases = {
      {"cmd \"a\" { exec = \"x\" deputy = \"h\"; }", "bad.cfg:1:22: expected ';'"},
      {"cmd \"a\" { exec = \"x\"; }", "bad.cfg:1:1: cmd \"a\" has no deputy"},
      {"cmd \"a\" { deputy = \"h\"; }", "has no exec"},
      {"\n\ncmd \"a\" { exec = \"x\"; deputy = \"h\"; colour = \"red\"; }",
       "bad.cfg:3:37: cmd \"a\": unknown attribute 'colour'"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; auto_respawn = \"yes\"; }",
       "must be \"true\" or \"false\""},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; stop_signal = 99; }", "must be a signal number"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; stop_time_allowed = -1; }",
       "must be a number of seconds > 0"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; exec = \"y\"; }", "attribute 'exec' given twice"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; }\ncmd \"a\" { exec = \"y\"; deputy = \"h\"; }",
       "bad.cfg:2:1: cmd \"a\" already defined at line 1"},
      {"cmd \"a\" { exec = \"x; deputy = \"h\"; }", "expected ';'"},
      {"cmd \"a\" { exec = \"unterminated\n", "bad.cfg:1:18: unterminated string"},
      {"group \"g\" { cmd \"a\" { exec = \"x\"; deputy = \"h\"; }", "missing '}' at end of group \"g\""},
      {"group \"a/b\" { }", "must be non-empty and contain no '/'"},
      {"thing \"a\" { }", "bad.cfg:1:1: expected 'cmd', 'group' or 'script', found 'thing'"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; } @", "unexpected character '@'"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; }\nscript \"s\" { start cmd \"b\"; }",
       "bad.cfg:2: script \"s\": cmd \"b\" does not exist"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; }\nscript \"s\" { start group \"g\"; }",
       "group \"g\" has no commands"},
      {"script \"s\" { run_script \"t\"; }", "script \"t\" does not exist"},
      {"script \"s\" { run_script \"t\"; }\nscript \"t\" { run_script \"s\"; }", "a cycle"},
      {"cmd \"a\" { exec = \"x\"; deputy = \"h\"; }\nscript \"s\" { start cmd \"a\" wait \"done\"; }",
       "status must be \"running\" or \"stopped\""},
      {"script \"s\" { wait ms -3; }", "wait ms needs a number of milliseconds"},
      {"script \"s\" { jump; }", "unknown script action 'jump'"},
      {"script \"s\" { }\nscript \"s\" { }", "script \"s\" defined twice"},
  };
  for (const auto& [text, expected] : cases) {
    const std::string error = ParseError(text);
    EXPECT_NE(error.find(expected), std::string::npos) << "input:\n" << text << "\nerror: " << error;
  }
  EXPECT_NE(ParseError("").find("no error"), std::string::npos);  // an empty set is valid
}

TEST(SheriffConfig, MissingFileIsAClearError) {
  try {
    SheriffConfig::LoadFile("/nonexistent/set.cfg");
    FAIL() << "no error";
  } catch (const ConfigSyntaxError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/set.cfg: cannot open"), std::string::npos);
  }
}

TEST(SheriffConfig, ShippedProcessSetsParseAndRunOnlyKnownPrograms) {
  const std::string dir = test::SourceDir() + "/config/procman";
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".cfg") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    const SheriffConfig config = SheriffConfig::LoadFile(entry.path().string());
    EXPECT_FALSE(config.commands.empty());
    for (const auto& command : config.commands) {
      const std::string program = ParseExecString(command.exec).argv[0];
      // Ours from the build, or a tool the setup script installs (lcm-logger).
      const bool ours = std::filesystem::exists(test::BinaryDir() + "/bin/" + program);
      const bool system_tool = std::filesystem::exists("/usr/bin/" + program);
      EXPECT_TRUE(ours || system_tool) << "cmd \"" << command.id << "\" runs " << program
                                       << ", which neither this build nor the setup script provides";
    }
    EXPECT_FALSE(LoadAllowList(entry.path().string()).empty());
  }
  EXPECT_GE(files, 1);
}

// LoadKeyFile(path) must throw a runtime_error whose message holds `expected`.
void ExpectKeyError(const std::function<std::vector<uint8_t>()>& load, const std::string& expected) {
  try {
    load();
    ADD_FAILURE() << "no error, expected one with: " << expected;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
  }
}

TEST(Signing, HmacSha256MatchesRfc4231AndKeysAreChecked) {
  // RFC 4231 test case 2: key "Jefe", data "what do ya want for nothing?".
  const std::vector<uint8_t> key = {'J', 'e', 'f', 'e'};
  const std::string data = "what do ya want for nothing?";
  const Hmac mac = HmacSha256(key, reinterpret_cast<const uint8_t*>(data.data()), data.size());
  const Hmac expected = {0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60, 0x75, 0x4e, 0x6a, 0x04, 0x24,
                         0x26, 0x08, 0x95, 0x75, 0xc7, 0x5a, 0x00, 0x3f, 0x08, 0x9d, 0x27,
                         0x39, 0x83, 0x9d, 0xec, 0x58, 0xb9, 0x64, 0xec, 0x38, 0x43};
  EXPECT_EQ(mac, expected);
  EXPECT_TRUE(SameHmac(mac.data(), expected.data()));
  Hmac other = expected;
  other[31] ^= 1;
  EXPECT_FALSE(SameHmac(mac.data(), other.data()));

  const std::string dir =
      std::filesystem::temp_directory_path() / ("procman_key_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/short") << "tooshort\n";
  std::ofstream(dir + "/good") << "0123456789abcdef0123\n";
  std::filesystem::permissions(dir + "/short", std::filesystem::perms::owner_read);
  std::filesystem::permissions(dir + "/good",
                               std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  ExpectKeyError([&] { return LoadKeyFile(dir + "/short"); }, "need at least 16");
  ExpectKeyError([&] { return LoadKeyFile(dir + "/missing"); }, "cannot open");
  ExpectKeyError([&] { return LoadKeyFile(dir); }, "not a regular file");
  EXPECT_EQ(LoadKeyFile(dir + "/good").size(), 20u);  // the trailing newline is not part of the key
  std::filesystem::remove_all(dir);
}

TEST(Signing, AKeyFileThatGroupOrOthersCanReadOrChangeIsRefused) {
  const std::string dir =
      std::filesystem::temp_directory_path() / ("procman_key_mode_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/key";
  std::ofstream(path) << "0123456789abcdef0123\n";
  using std::filesystem::perms;
  const std::vector<std::pair<perms, std::string>> refused = {
      {perms::owner_read | perms::owner_write | perms::group_read | perms::others_read, "0644"},
      {perms::owner_read | perms::group_read, "0440"},
      {perms::owner_read | perms::owner_write | perms::others_write, "0602"},
  };
  for (const auto& [mode, octal] : refused) {
    std::filesystem::permissions(path, mode);
    ExpectKeyError([&] { return LoadKeyFile(path); },
                   "key file " + path + ": mode " + octal +
                       " lets group or others read or change it; chmod 600 " + path);
  }
  std::filesystem::permissions(path, perms::owner_read);
  EXPECT_EQ(LoadKeyFile(path).size(), 20u);
  std::filesystem::permissions(path, perms::owner_read | perms::owner_write);
  EXPECT_EQ(LoadKeyFile(path).size(), 20u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace frontel::procman
