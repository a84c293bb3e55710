#pragma once
// Command-line options for the frontel programs: "--name value" and "--flag".
// Unknown options, stray arguments, missing values and bad numbers throw
// UsageError naming what was wrong; nothing is silently ignored. RunMain
// (process.h) answers --help/-h and turns a UsageError into the usage and
// exit status 2.

#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace frontel {

/// A command line the program cannot run: an unknown command, option or
/// argument, a missing value, a bad number.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class CommandLine {
 public:
  /// `flags` take no value; every other --option takes one.
  CommandLine(int argc, char** argv, int first, std::set<std::string> flags);

  /// Value of --name, or the fallback. The getters record the names they are
  /// asked for; Finish() then rejects any option given but never asked for.
  std::string String(const std::string& name, const std::string& fallback);
  double Double(const std::string& name, double fallback);
  long Int(const std::string& name, long fallback);
  bool Flag(const std::string& name);

  /// The positional arguments, which must number from `min` to `max`;
  /// `what` names them in the error ("one dataset folder"). Without this
  /// call Finish() rejects every positional argument.
  const std::vector<std::string>& Positional(size_t min, size_t max, const std::string& what);

  /// Throws UsageError for anything given that the program did not ask for.
  void Finish() const;

 private:
  std::optional<std::string> Take(const std::string& name);

  std::map<std::string, std::string> values_;
  std::set<std::string> flags_given_;
  std::set<std::string> flags_;
  std::set<std::string> asked_;
  std::vector<std::string> positional_;
  bool positional_asked_ = false;
};

}  // namespace frontel
