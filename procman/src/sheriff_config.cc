#include "frontel/procman/sheriff_config.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

namespace frontel::procman {
namespace {

struct Token {
  enum class Kind { kWord, kString, kNumber, kPunct, kEnd };
  Kind kind = Kind::kEnd;
  std::string text;
  int line = 1;
  int column = 1;
};

class Parser {
 public:
  Parser(const std::string& text, std::string source) : text_(text), source_(std::move(source)) { Advance(); }

  SheriffConfig ParseFile() {
    SheriffConfig config;
    config.source = source_;
    ParseBlockBody(config, "", /*top_level=*/true);
    return config;
  }

  [[noreturn]] void FailAt(int line, int column, const std::string& problem) const {
    throw ConfigSyntaxError(source_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                            problem);
  }
  [[noreturn]] void Fail(const std::string& problem) const { FailAt(token_.line, token_.column, problem); }

 private:
  std::string Describe(const Token& t) const {
    switch (t.kind) {
      case Token::Kind::kEnd:
        return "end of file";
      case Token::Kind::kString:
        return "\"" + t.text + "\"";
      default:
        return "'" + t.text + "'";
    }
  }

  void Advance() {
    // Skip blanks and comments.
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') Step();
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        Step();
      } else {
        break;
      }
    }
    token_ = Token{};
    token_.line = line_;
    token_.column = column_;
    if (pos_ >= text_.size()) return;
    const char c = text_[pos_];
    if (c == '"') {
      token_.kind = Token::Kind::kString;
      Step();
      while (true) {
        if (pos_ >= text_.size() || text_[pos_] == '\n')
          FailAt(token_.line, token_.column, "unterminated string");
        const char d = text_[pos_];
        if (d == '"') {
          Step();
          break;
        }
        if (d == '\\' && pos_ + 1 < text_.size()) {
          Step();
          const char e = text_[pos_];
          token_.text += e == 'n' ? '\n' : e == 't' ? '\t' : e;
          Step();
          continue;
        }
        token_.text += d;
        Step();
      }
    } else if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      token_.kind = Token::Kind::kWord;
      while (pos_ < text_.size() &&
             (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
        token_.text += text_[pos_];
        Step();
      }
    } else if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '.') {
      token_.kind = Token::Kind::kNumber;
      while (pos_ < text_.size() && (std::isalnum(static_cast<unsigned char>(text_[pos_])) ||
                                     text_[pos_] == '.' || text_[pos_] == '-' || text_[pos_] == '+')) {
        token_.text += text_[pos_];
        Step();
      }
    } else if (c == '{' || c == '}' || c == '=' || c == ';') {
      token_.kind = Token::Kind::kPunct;
      token_.text = std::string(1, c);
      Step();
    } else {
      FailAt(line_, column_, std::string("unexpected character '") + c + "'");
    }
  }

  void Step() {
    if (text_[pos_] == '\n') {
      ++line_;
      column_ = 1;
    } else {
      ++column_;
    }
    ++pos_;
  }

  bool IsPunct(const char* p) const { return token_.kind == Token::Kind::kPunct && token_.text == p; }
  bool IsWord(const char* w) const { return token_.kind == Token::Kind::kWord && token_.text == w; }

  void Expect(const char* punct) {
    if (!IsPunct(punct)) Fail(std::string("expected '") + punct + "', found " + Describe(token_));
    Advance();
  }
  std::string ExpectString(const std::string& what) {
    if (token_.kind != Token::Kind::kString)
      Fail("expected " + what + " (a quoted string), found " + Describe(token_));
    std::string s = token_.text;
    Advance();
    return s;
  }
  std::string ExpectWord(const std::string& what) {
    if (token_.kind != Token::Kind::kWord) Fail("expected " + what + ", found " + Describe(token_));
    std::string s = token_.text;
    Advance();
    return s;
  }

  void ParseBlockBody(SheriffConfig& config, const std::string& group, bool top_level) {
    while (true) {
      if (token_.kind == Token::Kind::kEnd) {
        if (!top_level) Fail("missing '}' at end of group \"" + group + "\"");
        return;
      }
      if (!top_level && IsPunct("}")) return;
      if (IsWord("cmd")) {
        ParseCommand(config, group);
      } else if (IsWord("group")) {
        const int line = token_.line, column = token_.column;
        Advance();
        const std::string name = ExpectString("group name");
        if (name.empty() || name.find('/') != std::string::npos) {
          FailAt(line, column, "group name \"" + name + "\" must be non-empty and contain no '/'");
        }
        Expect("{");
        ParseBlockBody(config, group.empty() ? name : group + "/" + name, false);
        Expect("}");
      } else if (IsWord("script")) {
        if (!top_level) Fail("a script must be at the top level, not inside group \"" + group + "\"");
        ParseScript(config);
      } else {
        Fail("expected 'cmd', 'group' or 'script', found " + Describe(token_));
      }
    }
  }

  void ParseCommand(SheriffConfig& config, const std::string& group) {
    CommandConfig command;
    command.line = token_.line;
    const int column = token_.column;
    Advance();
    command.id = ExpectString("command id");
    if (command.id.empty()) FailAt(command.line, column, "empty command id");
    command.group = group;
    Expect("{");
    std::set<std::string> seen;
    while (!IsPunct("}")) {
      const Token key = token_;
      const std::string name = ExpectWord("an attribute name");
      if (!seen.insert(name).second) FailAt(key.line, key.column, "attribute '" + name + "' given twice");
      Expect("=");
      const Token value = token_;
      if (value.kind != Token::Kind::kString && value.kind != Token::Kind::kNumber &&
          value.kind != Token::Kind::kWord) {
        Fail("expected a value for '" + name + "', found " + Describe(value));
      }
      Advance();
      Expect(";");
      auto bad = [&](const std::string& why) {
        FailAt(value.line, value.column,
               "cmd \"" + command.id + "\": " + name + " = " + Describe(value) + ": " + why);
      };
      if (name == "exec") {
        command.exec = value.text;
      } else if (name == "deputy" || name == "host") {
        command.deputy = value.text;
      } else if (name == "group") {
        if (!group.empty()) bad("a command inside group \"" + group + "\" cannot set its own group");
        command.group = value.text;
      } else if (name == "auto_respawn") {
        if (value.text == "true") {
          command.auto_respawn = true;
        } else if (value.text == "false") {
          command.auto_respawn = false;
        } else {
          bad("must be \"true\" or \"false\"");
        }
      } else if (name == "stop_signal") {
        long signal = -1;
        if (!ParseNumber(value.text, signal) || signal < 1 || signal > 64)
          bad("must be a signal number 1..64");
        command.stop_signal = static_cast<int>(signal);
      } else if (name == "stop_time_allowed") {
        double s = -1;
        if (!ParseNumber(value.text, s) || !(s > 0) || !std::isfinite(s))
          bad("must be a number of seconds > 0");
        command.stop_time_allowed_s = s;
      } else {
        FailAt(key.line, key.column,
               "cmd \"" + command.id + "\": unknown attribute '" + name +
                   "' (known: exec, deputy, host, group, auto_respawn, stop_signal, stop_time_allowed)");
      }
    }
    Advance();
    if (command.exec.empty()) FailAt(command.line, column, "cmd \"" + command.id + "\" has no exec");
    if (command.deputy.empty()) FailAt(command.line, column, "cmd \"" + command.id + "\" has no deputy");
    for (const auto& other : config.commands) {
      if (other.id == command.id) {
        FailAt(command.line, column,
               "cmd \"" + command.id + "\" already defined at line " + std::to_string(other.line));
      }
    }
    config.commands.push_back(std::move(command));
  }

  template <class T>
  static bool ParseNumber(const std::string& text, T& out) {
    std::istringstream in(text);
    in >> out;
    return !in.fail() && in.eof();
  }

  void ParseScript(SheriffConfig& config) {
    const int line = token_.line, column = token_.column;
    Advance();
    ScriptConfig script;
    script.name = ExpectString("script name");
    if (config.scripts.count(script.name))
      FailAt(line, column, "script \"" + script.name + "\" defined twice");
    Expect("{");
    while (!IsPunct("}")) {
      ScriptAction action;
      action.line = token_.line;
      const std::string verb = ExpectWord("a script action (start, stop, restart, wait, run_script)");
      if (verb == "start" || verb == "stop" || verb == "restart") {
        action.kind = verb == "start"  ? ScriptAction::Kind::kStart
                      : verb == "stop" ? ScriptAction::Kind::kStop
                                       : ScriptAction::Kind::kRestart;
        ParseTarget(action, /*allow_everything=*/true);
        if (IsWord("wait")) {
          Advance();
          action.wait_status = ExpectStatus();
        }
      } else if (verb == "wait") {
        if (IsWord("ms")) {
          Advance();
          action.kind = ScriptAction::Kind::kWaitMs;
          const Token value = token_;
          if (value.kind != Token::Kind::kNumber || !ParseNumber(value.text, action.wait_ms) ||
              action.wait_ms < 0) {
            Fail("wait ms needs a number of milliseconds >= 0, found " + Describe(value));
          }
          Advance();
        } else {
          action.kind = ScriptAction::Kind::kWaitStatus;
          ParseTarget(action, /*allow_everything=*/true);
          if (!IsWord("status")) Fail("expected 'status' after the wait target, found " + Describe(token_));
          Advance();
          action.wait_status = ExpectStatus();
        }
      } else if (verb == "run_script") {
        action.kind = ScriptAction::Kind::kRunScript;
        action.name = ExpectString("script name");
      } else {
        FailAt(action.line, column, "unknown script action '" + verb + "' in script \"" + script.name + "\"");
      }
      Expect(";");
      script.actions.push_back(std::move(action));
    }
    Advance();
    config.scripts.emplace(script.name, std::move(script));
  }

  void ParseTarget(ScriptAction& action, bool allow_everything) {
    if (IsWord("cmd")) {
      Advance();
      action.target = ScriptAction::Target::kCommand;
      action.name = ExpectString("command id");
    } else if (IsWord("group")) {
      Advance();
      action.target = ScriptAction::Target::kGroup;
      action.name = ExpectString("group name");
    } else if (allow_everything && IsWord("everything")) {
      Advance();
      action.target = ScriptAction::Target::kEverything;
    } else {
      Fail("expected 'cmd', 'group' or 'everything', found " + Describe(token_));
    }
  }

  std::string ExpectStatus() {
    const Token t = token_;
    const std::string status = ExpectString("a status");
    if (status != "running" && status != "stopped") {
      FailAt(t.line, t.column, "status must be \"running\" or \"stopped\", not \"" + status + "\"");
    }
    return status;
  }

  const std::string& text_;
  std::string source_;
  size_t pos_ = 0;
  int line_ = 1;
  int column_ = 1;
  Token token_;
};

void Validate(const SheriffConfig& config) {
  auto fail = [&](int line, const std::string& problem) {
    throw ConfigSyntaxError(config.source + ":" + std::to_string(line) + ": " + problem);
  };
  for (const auto& [name, script] : config.scripts) {
    for (const auto& action : script.actions) {
      if (action.kind == ScriptAction::Kind::kRunScript) {
        if (!config.scripts.count(action.name))
          fail(action.line, "script \"" + action.name + "\" does not exist");
      } else if (action.kind != ScriptAction::Kind::kWaitMs) {
        if (action.target == ScriptAction::Target::kCommand && !config.FindCommand(action.name)) {
          fail(action.line, "script \"" + name + "\": cmd \"" + action.name + "\" does not exist");
        }
        if (action.target == ScriptAction::Target::kGroup && config.CommandsInGroup(action.name).empty()) {
          fail(action.line, "script \"" + name + "\": group \"" + action.name + "\" has no commands");
        }
      }
    }
  }
  // run_script cycles would never end.
  std::map<std::string, int> state;  // 1 visiting, 2 done
  std::function<void(const std::string&)> visit = [&](const std::string& name) {
    state[name] = 1;
    for (const auto& action : config.scripts.at(name).actions) {
      if (action.kind != ScriptAction::Kind::kRunScript) continue;
      if (state[action.name] == 1)
        fail(action.line, "script \"" + name + "\" runs \"" + action.name + "\": a cycle");
      if (state[action.name] == 0) visit(action.name);
    }
    state[name] = 2;
  };
  for (const auto& [name, script] : config.scripts) {
    if (state[name] == 0) visit(name);
  }
}

}  // namespace

bool GroupContains(const std::string& path, const std::string& group) {
  if (path.empty()) return true;
  return group == path || (group.size() > path.size() && group.compare(0, path.size(), path) == 0 &&
                           group[path.size()] == '/');
}

SheriffConfig SheriffConfig::Parse(const std::string& text, const std::string& source) {
  Parser parser(text, source);
  SheriffConfig config = parser.ParseFile();
  Validate(config);
  return config;
}

SheriffConfig SheriffConfig::LoadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigSyntaxError(path + ": cannot open the process-set file");
  std::stringstream text;
  text << in.rdbuf();
  return Parse(text.str(), path);
}

const CommandConfig* SheriffConfig::FindCommand(const std::string& id) const {
  for (const auto& c : commands) {
    if (c.id == id) return &c;
  }
  return nullptr;
}

std::vector<const CommandConfig*> SheriffConfig::CommandsInGroup(const std::string& path) const {
  std::vector<const CommandConfig*> found;
  for (const auto& c : commands) {
    if (GroupContains(path, c.group)) found.push_back(&c);
  }
  return found;
}

}  // namespace frontel::procman
