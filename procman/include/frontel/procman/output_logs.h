#pragma once
// The sheriff's --output-dir: every command's output (PM_OUTPUT) appended to
// a file of its own, so a run folder keeps each process's log.

#include <fstream>
#include <map>
#include <memory>
#include <string>

namespace frontel::procman {

class OutputLogs {
 public:
  /// Creates `dir` if needed; throws std::runtime_error naming it when it
  /// cannot be created.
  explicit OutputLogs(std::string dir);

  /// Appends `text` to DIR/<command_id>.log, or DIR/deputy-<deputy_id>.log
  /// for a deputy's own messages (command_id ""). Characters other than
  /// letters, digits, '.', '_' and '-' in a name become '_' (names come off
  /// the bus). A file that cannot be written is reported once on stderr and
  /// its output dropped: logging never stops the sheriff.
  void Write(const std::string& deputy_id, const std::string& command_id, const std::string& text);

  /// The file a command's (or a deputy's) output goes to.
  std::string PathFor(const std::string& deputy_id, const std::string& command_id) const;

 private:
  std::string dir_;
  std::map<std::string, std::unique_ptr<std::ofstream>> files_;  // by path; null once it failed
};

}  // namespace frontel::procman
