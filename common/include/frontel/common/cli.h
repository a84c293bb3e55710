#pragma once
// Command-line options for the frontel programs: "--name value" and "--flag".
// Unknown options, missing values and bad numbers throw std::invalid_argument
// naming the option; nothing is silently ignored.

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace frontel {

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
  const std::vector<std::string>& positional() const { return positional_; }
  void Finish() const;

 private:
  std::optional<std::string> Take(const std::string& name);

  std::map<std::string, std::string> values_;
  std::set<std::string> flags_given_;
  std::set<std::string> flags_;
  std::set<std::string> asked_;
  std::vector<std::string> positional_;
};

}  // namespace frontel
