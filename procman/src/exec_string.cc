#include "frontel/procman/exec_string.h"

#include <cctype>
#include <cstdlib>
#include <stdexcept>

namespace frontel::procman {
namespace {

bool IsNameStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool IsNameChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

[[noreturn]] void Fail(const std::string& exec_str, size_t column, const std::string& problem) {
  throw std::invalid_argument("exec string '" + exec_str + "', column " + std::to_string(column + 1) + ": " +
                              problem);
}

// One word as it was written: its text after quote removal and expansion, and
// where the first unquoted '=' is (for NAME=VALUE), npos if none.
struct Word {
  std::string text;
  size_t unquoted_equals = std::string::npos;
  bool name_prefix_unquoted = true;  // nothing before the '=' was quoted or expanded
};

}  // namespace

std::optional<std::string> ProcessEnv(const std::string& name) {
  const char* value = std::getenv(name.c_str());
  if (value == nullptr) return std::nullopt;
  return std::string(value);
}

ExecCommand ParseExecString(const std::string& s, const EnvLookup& lookup) {
  std::vector<Word> words;
  size_t i = 0;
  const size_t n = s.size();

  // Expands $NAME or ${NAME} starting at s[i] == '$'; advances i past it.
  auto expand = [&](std::string& out) {
    const size_t start = i;
    ++i;
    std::string name;
    if (i < n && s[i] == '{') {
      const size_t close = s.find('}', i);
      if (close == std::string::npos) Fail(s, start, "unterminated ${");
      name = s.substr(i + 1, close - i - 1);
      if (name.empty() || !IsNameStart(name[0])) Fail(s, start, "bad variable name in ${" + name + "}");
      for (char c : name) {
        if (!IsNameChar(c)) Fail(s, start, "bad variable name in ${" + name + "}");
      }
      i = close + 1;
    } else if (i < n && IsNameStart(s[i])) {
      while (i < n && IsNameChar(s[i])) name += s[i++];
    } else {
      out += '$';  // a lone '$' stays literal, as in sh
      return;
    }
    if (auto value = lookup(name)) out += *value;
  };

  while (i < n) {
    while (i < n && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i >= n) break;
    Word word;
    while (i < n && !std::isspace(static_cast<unsigned char>(s[i]))) {
      const char c = s[i];
      if (c == '\'') {
        const size_t close = s.find('\'', i + 1);
        if (close == std::string::npos) Fail(s, i, "unterminated single quote");
        word.text += s.substr(i + 1, close - i - 1);
        if (word.unquoted_equals == std::string::npos) word.name_prefix_unquoted = false;
        i = close + 1;
      } else if (c == '"') {
        const size_t open = i++;
        if (word.unquoted_equals == std::string::npos) word.name_prefix_unquoted = false;
        while (true) {
          if (i >= n) Fail(s, open, "unterminated double quote");
          if (s[i] == '"') {
            ++i;
            break;
          }
          if (s[i] == '\\' && i + 1 < n && (s[i + 1] == '"' || s[i + 1] == '\\' || s[i + 1] == '$')) {
            word.text += s[i + 1];
            i += 2;
          } else if (s[i] == '$') {
            expand(word.text);
          } else {
            word.text += s[i++];
          }
        }
      } else if (c == '\\') {
        if (i + 1 >= n) Fail(s, i, "trailing backslash");
        if (word.unquoted_equals == std::string::npos) word.name_prefix_unquoted = false;
        word.text += s[i + 1];
        i += 2;
      } else if (c == '$') {
        if (word.unquoted_equals == std::string::npos) word.name_prefix_unquoted = false;
        expand(word.text);
      } else {
        if (c == '=' && word.unquoted_equals == std::string::npos) word.unquoted_equals = word.text.size();
        word.text += c;
        ++i;
      }
    }
    words.push_back(std::move(word));
  }

  ExecCommand command;
  size_t w = 0;
  for (; w < words.size(); ++w) {
    const Word& word = words[w];
    const size_t eq = word.unquoted_equals;
    if (eq == std::string::npos || eq == 0 || !word.name_prefix_unquoted) break;
    const std::string name = word.text.substr(0, eq);
    bool is_name = IsNameStart(name[0]);
    for (char c : name) is_name = is_name && IsNameChar(c);
    if (!is_name) break;
    command.environment.emplace_back(name, word.text.substr(eq + 1));
  }
  for (; w < words.size(); ++w) command.argv.push_back(words[w].text);
  if (command.argv.empty()) Fail(s, s.size(), "no program to run");
  return command;
}

}  // namespace frontel::procman
