#include "frontel/procman/output_logs.h"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace frontel::procman {
namespace {

std::string SafeName(const std::string& name) {
  std::string out = name.empty() ? "_" : name;
  for (char& c : out) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') c = '_';
  }
  if (out == "." || out == "..") out = "_";
  return out;
}

}  // namespace

OutputLogs::OutputLogs(std::string dir) : dir_(std::move(dir)) {
  std::error_code error;
  std::filesystem::create_directories(dir_, error);
  if (error || !std::filesystem::is_directory(dir_)) {
    throw std::runtime_error("--output-dir " + dir_ + ": cannot create it (" + error.message() + ")");
  }
}

std::string OutputLogs::PathFor(const std::string& deputy_id, const std::string& command_id) const {
  const std::string name = command_id.empty() ? "deputy-" + SafeName(deputy_id) : SafeName(command_id);
  return dir_ + "/" + name + ".log";
}

void OutputLogs::Write(const std::string& deputy_id, const std::string& command_id, const std::string& text) {
  const std::string path = PathFor(deputy_id, command_id);
  auto [it, added] = files_.try_emplace(path);
  if (added) {
    it->second = std::make_unique<std::ofstream>(path, std::ios::app);
    if (!*it->second) {
      std::fprintf(stderr, "frontel-sheriff: cannot write %s; that output is not kept\n", path.c_str());
      it->second.reset();
    }
  }
  if (!it->second) return;
  *it->second << text;
  it->second->flush();  // a crash or kill of the sheriff keeps what was said
}

}  // namespace frontel::procman
