#pragma once
// Options shared by frontel-deputy and frontel-sheriff --lone.

#include <optional>
#include <set>
#include <string>
#include <vector>

namespace frontel::procman {

/// The exec strings of every command in a process-set file: the deputy's
/// allow-list. Throws ConfigSyntaxError for a bad file.
std::set<std::string> LoadAllowList(const std::string& process_set_file);

/// Puts the folder of the running program first in PATH, so that commands
/// like "frontel-bustool echo" find the programs built beside the deputy.
void PrependOwnDirectoryToPath();

}  // namespace frontel::procman
