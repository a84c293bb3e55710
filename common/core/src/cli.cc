#include "frontel/common/cli.h"

#include <cmath>
#include <stdexcept>

namespace frontel {

CommandLine::CommandLine(int argc, char** argv, int first, std::set<std::string> flags)
    : flags_(std::move(flags)) {
  for (int i = first; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.size() > 1 && arg[0] == '-' && arg[1] != '-') throw UsageError("unknown option " + arg);
    if (arg.rfind("--", 0) != 0) {
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::optional<std::string> value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (flags_.count(name)) {
      if (value) throw UsageError("option --" + name + " takes no value");
      flags_given_.insert(name);
      continue;
    }
    if (!value) {
      if (i + 1 >= argc) throw UsageError("option --" + name + " needs a value");
      value = argv[++i];
    }
    values_[name] = *value;
  }
}

std::optional<std::string> CommandLine::Take(const std::string& name) {
  asked_.insert(name);
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string CommandLine::String(const std::string& name, const std::string& fallback) {
  return Take(name).value_or(fallback);
}

double CommandLine::Double(const std::string& name, double fallback) {
  const auto text = Take(name);
  if (!text) return fallback;
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(*text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text->size() || !std::isfinite(value)) {
    throw UsageError("option --" + name + ": '" + *text + "' is not a finite number");
  }
  return value;
}

long CommandLine::Int(const std::string& name, long fallback) {
  const auto text = Take(name);
  if (!text) return fallback;
  size_t used = 0;
  long value = 0;
  try {
    value = std::stol(*text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text->size()) throw UsageError("option --" + name + ": '" + *text + "' is not an integer");
  return value;
}

bool CommandLine::Flag(const std::string& name) {
  asked_.insert(name);
  return flags_given_.count(name) > 0;
}

const std::vector<std::string>& CommandLine::Positional(size_t min, size_t max, const std::string& what) {
  positional_asked_ = true;
  if (positional_.size() < min || positional_.size() > max) {
    throw UsageError("expected " + what + ", got " + std::to_string(positional_.size()) + " argument" +
                     (positional_.size() == 1 ? "" : "s"));
  }
  return positional_;
}

void CommandLine::Finish() const {
  if (!positional_asked_ && !positional_.empty()) {
    throw UsageError("unexpected argument '" + positional_.front() + "'");
  }
  for (const auto& [name, value] : values_) {
    if (!asked_.count(name)) throw UsageError("unknown option --" + name);
  }
  for (const auto& name : flags_given_) {
    if (!asked_.count(name)) throw UsageError("unknown option --" + name);
  }
}

}  // namespace frontel
