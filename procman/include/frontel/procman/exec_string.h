#pragma once
// procman's exec_str: split like a shell would (quotes, backslashes), with
// leading NAME=VALUE words setting the environment and ${VAR} / $VAR
// expanded outside single quotes. No globbing, pipes or redirection: a
// command that needs them runs `sh -c '...'`.

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace frontel::procman {

struct ExecCommand {
  std::vector<std::pair<std::string, std::string>> environment;  ///< leading NAME=VALUE words, in order
  std::vector<std::string> argv;                                 ///< argv[0] is looked up in PATH
};

/// Looks up an environment variable; nullopt when unset (it expands to "").
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;

/// The process environment.
std::optional<std::string> ProcessEnv(const std::string& name);

/// Splits `exec_str`; throws std::invalid_argument naming the problem and its
/// column (unterminated quote, trailing backslash, bad ${...}, no program).
ExecCommand ParseExecString(const std::string& exec_str, const EnvLookup& lookup = ProcessEnv);

}  // namespace frontel::procman
