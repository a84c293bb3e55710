// procman's text inputs: the first byte picks
//   0  the process-set parser SheriffConfig::Parse (config/procman/*.cfg),
//      then every command's exec string through ParseExecString, as the
//      deputy splits it;
//   1  the exec-string splitter ParseExecString on the rest, with a fixed
//      environment.
// Properties: bad input is refused with ConfigSyntaxError (the parser) or
// std::invalid_argument (the splitter); a split command, written back with
// every word single-quoted, splits again to the same environment and argv.

#include <filesystem>
#include <map>
#include <stdexcept>

#include "frontel/procman/exec_string.h"
#include "frontel/procman/sheriff_config.h"
#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

std::optional<std::string> Env(const std::string& name) {
  static const std::map<std::string, std::string> env = {
      {"HOME", "/home/frontel"}, {"SPACED", "a b  c"}, {"EMPTY", ""}, {"QUOTE", "it's \"x\""}};
  const auto it = env.find(name);
  if (it == env.end()) return std::nullopt;
  return it->second;
}

std::string Quote(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

void SplitAndCheck(const std::string& exec_str) {
  procman::ExecCommand command;
  try {
    command = procman::ParseExecString(exec_str, Env);
  } catch (const std::invalid_argument&) {
    return;
  }
  if (command.argv.empty()) Fail("ParseExecString accepted '" + exec_str + "' with no program");
  std::string again;
  for (const auto& [name, value] : command.environment) again += name + "=" + Quote(value) + " ";
  for (const auto& word : command.argv) again += Quote(word) + " ";
  const procman::ExecCommand back = procman::ParseExecString(again, Env);
  if (back.environment != command.environment || back.argv != command.argv) {
    Fail("'" + exec_str + "' split, quoted back as '" + again + "', splits otherwise");
  }
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  namespace fs = std::filesystem;
  std::vector<Seed> seeds;
  for (const auto& entry : fs::directory_iterator(SourcePath("config/procman"))) {
    if (entry.path().extension() != ".cfg") continue;
    seeds.push_back({"cfg-" + entry.path().filename().string(), Concat({0}, ReadFileBytes(entry.path().string()))});
  }
  const char* const execs[] = {
      "build/bin/frontel-sim --config config/system.yaml",
      "A=1 B='two words' prog \"$HOME/x\" ${SPACED} 'lit $HOME' a\\ b",
      "sh -c 'lcm-logger --force \"$RUN/log.lcmlog\"'",
      "X=\"${QUOTE}\" env",
  };
  int i = 0;
  for (const char* e : execs) {
    const std::string s(e);
    seeds.push_back({"exec-" + std::to_string(i++), Concat({1}, std::vector<uint8_t>(s.begin(), s.end()))});
  }
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  if (size < 1 || data[0] > 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] == 1) {
    SplitAndCheck(text);
    return 0;
  }
  procman::SheriffConfig config;
  try {
    config = procman::SheriffConfig::Parse(text, "fuzz.cfg");
  } catch (const procman::ConfigSyntaxError&) {
    return 0;
  }
  for (const auto& command : config.commands) SplitAndCheck(command.exec);
  return 0;
}
