// lcm_check_gen: reads .lcm files and writes, per struct, the header
// <out>/<package>/<struct>.hpp that includes lcm-gen's header and defines
// frontel::wire::WireCheck<package::struct> (bounded pre-decode walk, minimum
// encoded size, sample encoder; see include/frontel/wire/wire_check.h), plus
// <out>/<package>/wire_types.hpp listing every type of the package; and per
// struct <out>/<package>/<struct>_fields.hpp, its reflection
// (frontel::wire::Fields, include/frontel/wire/fields.h), with
// <out>/<package>/fields_all.hpp including them all. Files whose text did
// not change are left untouched.
//
//   lcm_check_gen --package PKG --out DIR --raw-include PREFIX FILE.lcm...
//
// PREFIX is how a generated header reaches lcm-gen's output, relative to
// itself (e.g. "../../raw/": then "../../raw/frontel/pose_t.hpp").
//
// The grammar read is LCM's: `package a;`, `struct s { ... }`, members
// `type name[dim]...;` (comma lists too) with primitive types, strings,
// nested structs (optionally package-qualified), fixed dimensions (integer
// literals) and variable ones (an earlier integer member of the struct),
// `const type NAME = value, ...;` lines (skipped), // and /* */ comments.
// Anything else is an error naming the file and line.

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

struct Token {
  std::string text;
  int line = 0;
};

struct Dim {
  bool fixed = true;
  int64_t size = 0;   // fixed
  std::string field;  // variable: the member holding the count
};

struct Member {
  std::string type;  // as written
  std::string name;
  std::vector<Dim> dims;
  int line = 0;
};

struct Struct {
  std::string package;
  std::string name;
  std::string file;
  std::vector<Member> members;
};

[[noreturn]] void Fail(const std::string& file, int line, const std::string& what) {
  throw std::runtime_error(file + ":" + std::to_string(line) + ": " + what);
}

std::vector<Token> Tokenize(const std::string& file, const std::string& text) {
  std::vector<Token> tokens;
  int line = 1;
  size_t i = 0;
  auto word_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.'; };
  while (i < text.size()) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (text.compare(i, 2, "//") == 0) {
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (text.compare(i, 2, "/*") == 0) {
      const size_t end = text.find("*/", i + 2);
      if (end == std::string::npos) Fail(file, line, "unterminated /* comment");
      for (size_t j = i; j < end; ++j) line += text[j] == '\n';
      i = end + 2;
    } else if (std::string("{}[];=,").find(c) != std::string::npos) {
      tokens.push_back({std::string(1, c), line});
      ++i;
    } else if (word_char(c) || c == '-' || c == '+') {
      // Identifiers, qualified names and numbers (const values: -1, 0x7f, 1.5e-3).
      size_t j = i + 1;
      while (j < text.size() &&
             (word_char(text[j]) || ((text[j] == '-' || text[j] == '+') && (text[j - 1] == 'e' || text[j - 1] == 'E'))))
        ++j;
      tokens.push_back({text.substr(i, j - i), line});
      i = j;
    } else {
      Fail(file, line, std::string("unexpected character '") + c + "'");
    }
  }
  return tokens;
}

const std::map<std::string, int>& PrimitiveSizes() {
  static const std::map<std::string, int> sizes{{"int8_t", 1}, {"int16_t", 2}, {"int32_t", 4}, {"int64_t", 8},
                                                {"byte", 1},   {"boolean", 1}, {"float", 4},   {"double", 8}};
  return sizes;
}
bool IsInteger(const std::string& t) { return t == "int8_t" || t == "int16_t" || t == "int32_t" || t == "int64_t"; }
bool IsIdentifier(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return true;
}

class Parser {
 public:
  Parser(std::string file, std::vector<Token> tokens) : file_(std::move(file)), tokens_(std::move(tokens)) {}

  std::vector<Struct> Parse() {
    std::vector<Struct> structs;
    std::string package;
    while (!AtEnd()) {
      const Token t = Next();
      if (t.text == "package") {
        package = Next().text;
        for (char c : package) {
          if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
            Fail(file_, t.line, "package '" + package + "': only single-level package names are supported");
          }
        }
        Expect(";");
      } else if (t.text == "struct") {
        if (package.empty()) Fail(file_, t.line, "struct before a package line (a package is required)");
        structs.push_back(ParseStruct(package));
      } else {
        Fail(file_, t.line, "expected 'package' or 'struct', got '" + t.text + "'");
      }
    }
    if (structs.empty()) Fail(file_, 1, "no struct");
    return structs;
  }

 private:
  bool AtEnd() const { return pos_ >= tokens_.size(); }
  const Token& Next() {
    if (AtEnd()) Fail(file_, tokens_.empty() ? 1 : tokens_.back().line, "unexpected end of file");
    return tokens_[pos_++];
  }
  const Token& Peek() {
    if (AtEnd()) Fail(file_, tokens_.empty() ? 1 : tokens_.back().line, "unexpected end of file");
    return tokens_[pos_];
  }
  void Expect(const std::string& s) {
    const Token& t = Next();
    if (t.text != s) Fail(file_, t.line, "expected '" + s + "', got '" + t.text + "'");
  }
  std::string Identifier(const char* what) {
    const Token& t = Next();
    if (!IsIdentifier(t.text)) Fail(file_, t.line, std::string("expected ") + what + ", got '" + t.text + "'");
    return t.text;
  }

  Struct ParseStruct(const std::string& package) {
    Struct s;
    s.package = package;
    s.file = file_;
    s.name = Identifier("a struct name");
    Expect("{");
    std::map<std::string, std::string> declared;  // member -> type
    while (Peek().text != "}") {
      const Token first = Next();
      if (first.text == "const") {
        const Token type = Next();
        if (PrimitiveSizes().count(type.text) == 0 || type.text == "byte" || type.text == "boolean") {
          Fail(file_, type.line, "const of type '" + type.text + "' (only integer and floating types)");
        }
        for (;;) {
          Identifier("a const name");
          Expect("=");
          Next();  // the value: lcm-gen checks it; it takes no bytes on the wire
          const Token& sep = Next();
          if (sep.text == ";") break;
          if (sep.text != ",") Fail(file_, sep.line, "expected ',' or ';' after a const value, got '" + sep.text + "'");
        }
        continue;
      }
      if (first.text == "enum") Fail(file_, first.line, "enums are not supported");
      const std::string type = first.text;
      if (type != "string" && PrimitiveSizes().count(type) == 0) {
        const size_t dot = type.find('.');
        const std::string base = dot == std::string::npos ? type : type.substr(dot + 1);
        const std::string pkg = dot == std::string::npos ? package : type.substr(0, dot);
        if (!IsIdentifier(base) || !IsIdentifier(pkg)) Fail(file_, first.line, "bad type name '" + type + "'");
        if (pkg == package && base == s.name) {
          Fail(file_, first.line, "struct " + s.name + " contains itself (recursive types are not supported)");
        }
      }
      for (;;) {
        Member m;
        m.type = type;
        m.line = first.line;
        m.name = Identifier("a member name");
        if (declared.count(m.name)) Fail(file_, first.line, "member '" + m.name + "' declared twice");
        while (Peek().text == "[") {
          Next();
          const Token d = Next();
          Dim dim;
          if (!d.text.empty() && std::isdigit(static_cast<unsigned char>(d.text[0]))) {
            char* end = nullptr;
            const long long v = std::strtoll(d.text.c_str(), &end, 0);
            if (*end != '\0' || v < 0) Fail(file_, d.line, "bad array size '" + d.text + "'");
            dim.size = v;
          } else {
            auto it = declared.find(d.text);
            if (it == declared.end()) {
              Fail(file_, d.line, "array size '" + d.text + "' is not an earlier member of " + s.name);
            }
            if (it->second == "array") Fail(file_, d.line, "array size '" + d.text + "' is itself an array");
            if (!IsInteger(it->second)) {
              Fail(file_, d.line, "array size '" + d.text + "' is a " + it->second + ", not an integer");
            }
            dim.fixed = false;
            dim.field = d.text;
          }
          Expect("]");
          m.dims.push_back(dim);
        }
        declared[m.name] = m.dims.empty() ? type : "array";
        s.members.push_back(m);
        const Token& sep = Next();
        if (sep.text == ";") break;
        if (sep.text != ",") Fail(file_, sep.line, "expected ',' or ';' after a member, got '" + sep.text + "'");
      }
    }
    Next();  // }
    return s;
  }

  std::string file_;
  std::vector<Token> tokens_;
  size_t pos_ = 0;
};

std::string CxxType(const std::string& type, const std::string& package) {
  const size_t dot = type.find('.');
  if (dot == std::string::npos) return "::" + package + "::" + type;
  return "::" + type.substr(0, dot) + "::" + type.substr(dot + 1);
}

std::string Label(const Member& m) {
  std::string label = m.name;
  for (const Dim& d : m.dims) label += "[" + (d.fixed ? std::to_string(d.size) : d.field) + "]";
  return label;
}

std::string Quote(const std::string& s) { return "\"" + s + "\""; }

// The minimum encoded size of one element of m's type, as a C++ expression.
std::string ElementMin(const Member& m, const std::string& package) {
  if (m.type == "string") return "5";
  auto it = PrimitiveSizes().find(m.type);
  if (it != PrimitiveSizes().end()) return std::to_string(it->second);
  return "WireCheck<" + CxxType(m.type, package) + ">::kMinSize";
}

std::string Generate(const Struct& s, const std::string& raw_include) {
  const std::string self = CxxType(s.name, s.package);
  std::set<std::string> counts;
  for (const Member& m : s.members)
    for (const Dim& d : m.dims)
      if (!d.fixed) counts.insert(d.field);

  std::ostringstream min, body, sample;
  min << "0";
  for (const Member& m : s.members) {
    const bool primitive = PrimitiveSizes().count(m.type) > 0;
    const bool nested = !primitive && m.type != "string";
    const std::string emin = ElementMin(m, s.package);
    const std::string label = Quote(Label(m));
    if (m.dims.empty()) {
      min << " + " << emin;
      if (primitive) {
        const int w = PrimitiveSizes().at(m.type);
        if (counts.count(m.name)) {
          body << "    if (!c.Int(" << w << ", " << Quote(m.name) << ", &count_" << m.name << ", true)) return false;\n";
          sample << "    w.Int(" << w << ", n);\n";
        } else {
          body << "    if (!c.Skip(" << w << ", " << Quote(m.name) << ")) return false;\n";
          sample << "    w.Zeros(" << w << ");\n";
        }
      } else if (m.type == "string") {
        body << "    if (!c.String(" << Quote(m.name) << ")) return false;\n";
        sample << "    w.String();\n";
      } else {
        body << "    c.Enter(" << Quote(m.name) << ");\n"
             << "    if (!WireCheck<" << CxxType(m.type, s.package) << ">::Body(c)) return false;\n"
             << "    c.Leave();\n";
        sample << "    WireCheck<" << CxxType(m.type, s.package) << ">::Sample(w, n);\n";
      }
      continue;
    }
    bool all_fixed = true;
    std::string fixed_product = "1", dims_init, sample_count = "1";
    for (const Dim& d : m.dims) {
      if (!dims_init.empty()) dims_init += ", ";
      if (d.fixed) {
        fixed_product += " * " + std::to_string(d.size);
        dims_init += std::to_string(d.size);
        sample_count += " * " + std::to_string(d.size);
      } else {
        all_fixed = false;
        dims_init += "count_" + d.field;
        sample_count += " * n";
      }
    }
    if (all_fixed) min << " + (" << fixed_product << ") * " << emin;
    if (nested) {
      body << "    static_assert(" << emin << " > 0, \"" << s.name << "." << m.name
           << ": an array of a type that encodes to 0 bytes cannot be bounded\");\n";
    }
    body << "    {\n"
         << "      const int64_t dims[] = {" << dims_init << "};\n"
         << "      uint64_t elements = 0;\n"
         << "      if (!c.Array(" << label << ", dims, " << m.dims.size() << ", " << emin
         << ", &elements)) return false;\n";
    sample << "    {\n      const int64_t elements = " << sample_count << ";\n";
    if (primitive) {
      const int w = PrimitiveSizes().at(m.type);
      body << "      if (!c.Skip(elements * " << w << ", " << label << ")) return false;\n";
      sample << "      w.Zeros(static_cast<uint64_t>(elements) * " << w << ");\n";
    } else {
      body << "      for (uint64_t i = 0; i < elements; ++i) {\n"
           << "        c.Enter(" << Quote(m.name) << ", static_cast<int64_t>(i));\n";
      if (m.type == "string") {
        body << "        if (!c.String(\"\")) return false;\n";
        sample << "      for (int64_t i = 0; i < elements; ++i) w.String();\n";
      } else {
        body << "        if (!WireCheck<" << CxxType(m.type, s.package) << ">::Body(c)) return false;\n";
        sample << "      for (int64_t i = 0; i < elements; ++i) WireCheck<" << CxxType(m.type, s.package)
               << ">::Sample(w, n);\n";
      }
      body << "        c.Leave();\n"
           << "      }\n";
    }
    body << "    }\n";
    sample << "    }\n";
  }

  std::ostringstream out;
  out << "// Generated by lcm_check_gen from " << s.file.substr(s.file.find_last_of('/') + 1) << ": do not edit.\n"
      << "// lcm-gen's " << s.package << "::" << s.name << " plus its bounded pre-decode check\n"
      << "// (frontel/wire/wire_check.h).\n"
      << "#ifndef FRONTEL_WIRE_" << s.package << "_" << s.name << "_HPP\n"
      << "#define FRONTEL_WIRE_" << s.package << "_" << s.name << "_HPP\n\n"
      << "#include \"" << raw_include << s.package << "/" << s.name << ".hpp\"\n"
      << "#include \"frontel/wire/wire_check.h\"\n\n"
      << "namespace frontel::wire {\n\n"
      << "template <>\n"
      << "struct WireCheck<" << self << "> {\n"
      << "  /// Fewest bytes an encoding takes (every variable array empty).\n"
      << "  static constexpr uint64_t kMinSize = " << min.str() << ";\n\n"
      << "  /// Walks one encoded " << s.name << " (no fingerprint) at c.\n"
      << "  static bool Body(Cursor& c) {\n";
  for (const std::string& f : counts) out << "    int64_t count_" << f << " = 0;\n";
  out << body.str() << "    return true;\n  }\n\n"
      << "  /// Appends a valid encoding (no fingerprint) whose every count is n.\n"
      << "  static void Sample(SampleWriter& w, int64_t n) {\n"
      << "    (void)w;\n    (void)n;\n"
      << sample.str() << "  }\n};\n\n"
      << "}  // namespace frontel::wire\n\n"
      << "#endif\n";
  return out.str();
}


// JSON Schema of one element of m's type, as a C++ expression of type std::string.
std::string ElementSchema(const Member& m, const std::string& package) {
  if (m.type == "string") return "std::string(R\"({\"type\":\"string\"})\")";
  if (m.type == "boolean") return "std::string(R\"({\"type\":\"boolean\"})\")";
  if (m.type == "float" || m.type == "double") return "std::string(R\"({\"type\":[\"number\",\"null\"]})\")";
  if (PrimitiveSizes().count(m.type)) return "std::string(R\"({\"type\":\"integer\"})\")";
  return "Fields<" + CxxType(m.type, package) + ">::JsonSchema()";
}

// <package>/<struct>_fields.hpp: frontel::wire::Fields<package::struct>
// (frontel/wire/fields.h): the members in order for a visitor, and the JSON
// Schema of the message's JSON form.
std::string GenerateFields(const Struct& s) {
  const std::string self = CxxType(s.name, s.package);
  std::set<std::string> nested_types;
  for (const Member& m : s.members) {
    if (m.type != "string" && PrimitiveSizes().count(m.type) == 0) nested_types.insert(m.type);
  }
  std::ostringstream out;
  out << "// Generated by lcm_check_gen from " << s.file.substr(s.file.find_last_of('/') + 1) << ": do not edit.\n"
      << "// Reflection of " << s.package << "::" << s.name << " (frontel/wire/fields.h).\n"
      << "#ifndef FRONTEL_FIELDS_" << s.package << "_" << s.name << "_HPP\n"
      << "#define FRONTEL_FIELDS_" << s.package << "_" << s.name << "_HPP\n\n"
      << "#include <string>\n\n"
      << "#include \"" << s.package << "/" << s.name << ".hpp\"\n";
  for (const std::string& t : nested_types) {
    const size_t dot = t.find('.');
    const std::string pkg = dot == std::string::npos ? s.package : t.substr(0, dot);
    const std::string base = dot == std::string::npos ? t : t.substr(dot + 1);
    out << "#include \"" << pkg << "/" << base << "_fields.hpp\"\n";
  }
  out << "#include \"frontel/wire/fields.h\"\n\n"
      << "namespace frontel::wire {\n\n"
      << "template <>\n"
      << "struct Fields<" << self << "> {\n"
      << "  static constexpr const char* kTypeName = \"" << s.package << "." << s.name << "\";\n\n"
      << "  template <class V>\n"
      << "  static void Visit(const " << self << "& m, V& v) {\n";
  for (const Member& m : s.members) {
    if (m.type == "boolean") {
      out << "    v(\"" << m.name << "\", Boolean<decltype(m." << m.name << ")>{m." << m.name << "});\n";
    } else {
      out << "    v(\"" << m.name << "\", m." << m.name << ");\n";
    }
  }
  out << "    (void)m;\n    (void)v;\n  }\n\n"
      << "  static std::string JsonSchema() {\n"
      << "    std::string s = R\"({\"type\":\"object\",\"title\":\"" << s.package << "." << s.name
      << "\",\"properties\":{)\";\n";
  bool first = true;
  for (const Member& m : s.members) {
    std::string schema;
    if (m.type == "byte" && m.dims.size() == 1) {
      schema = "std::string(R\"({\"type\":\"string\",\"contentEncoding\":\"base64\"})\")";
    } else {
      schema = ElementSchema(m, s.package);
      for (size_t i = 0; i < m.dims.size(); ++i) {
        schema = "std::string(R\"({\"type\":\"array\",\"items\":)\") + " + schema + " + \"}\"";
      }
    }
    out << "    s += std::string(\"" << (first ? "" : ",") << "\\\"" << m.name << "\\\":\") + " << schema << ";\n";
    first = false;
  }
  out << "    s += R\"(},\"required\":[)\";\n";
  first = true;
  for (const Member& m : s.members) {
    out << "    s += \"" << (first ? "" : ",") << "\\\"" << m.name << "\\\"\";\n";
    first = false;
  }
  out << "    s += \"]}\";\n    return s;\n  }\n};\n\n"
      << "}  // namespace frontel::wire\n\n"
      << "#endif\n";
  return out.str();
}

// Rewrites a file only when its text changes, so that regenerating (a new
// generator binary) does not touch every header and rebuild every user.
void Write(const std::string& path, const std::string& text) {
  {
    std::ifstream in(path, std::ios::binary);
    if (in) {
      std::stringstream old;
      old << in.rdbuf();
      if (old.str() == text) return;
    }
  }
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) {
  std::string package, out_dir, raw_include;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "usage: lcm_check_gen --package PKG --out DIR --raw-include PREFIX FILE.lcm...\n";
      return 0;
    }
    if ((a == "--package" || a == "--out" || a == "--raw-include") && i + 1 < argc) {
      (a == "--package" ? package : a == "--out" ? out_dir : raw_include) = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      std::cerr << "lcm_check_gen: unknown option " << a << "\n"
                << "usage: lcm_check_gen --package PKG --out DIR --raw-include PREFIX FILE.lcm...\n";
      return 2;
    } else {
      files.push_back(a);
    }
  }
  if (package.empty() || out_dir.empty() || files.empty()) {
    std::cerr << "usage: lcm_check_gen --package PKG --out DIR --raw-include PREFIX FILE.lcm...\n";
    return 2;
  }
  try {
    std::vector<std::string> names;
    for (const std::string& file : files) {
      std::ifstream in(file, std::ios::binary);
      if (!in) throw std::runtime_error("cannot read " + file);
      std::stringstream text;
      text << in.rdbuf();
      for (const Struct& s : Parser(file, Tokenize(file, text.str())).Parse()) {
        if (s.package != package) {
          Fail(file, 1, "package '" + s.package + "' but this target generates package '" + package + "'");
        }
        Write(out_dir + "/" + package + "/" + s.name + ".hpp", Generate(s, raw_include));
        Write(out_dir + "/" + package + "/" + s.name + "_fields.hpp", GenerateFields(s));
        names.push_back(s.name);
      }
    }
    std::ostringstream all;
    all << "// Generated by lcm_check_gen: every LCM type of package " << package << ".\n"
        << "#ifndef FRONTEL_WIRE_" << package << "_WIRE_TYPES_HPP\n"
        << "#define FRONTEL_WIRE_" << package << "_WIRE_TYPES_HPP\n\n#include <tuple>\n\n";
    for (const std::string& n : names) all << "#include \"" << package << "/" << n << ".hpp\"\n";
    all << "\nnamespace frontel::wire {\n\nusing " << package << "_types = std::tuple<";
    for (size_t i = 0; i < names.size(); ++i) all << (i ? ",\n    " : "\n    ") << "::" << package << "::" << names[i];
    all << ">;\n\n}  // namespace frontel::wire\n\n#endif\n";
    Write(out_dir + "/" + package + "/wire_types.hpp", all.str());
    std::ostringstream fields;
    fields << "// Generated by lcm_check_gen: the reflection of every LCM type of package " << package << ".\n"
           << "#ifndef FRONTEL_FIELDS_" << package << "_ALL_HPP\n"
           << "#define FRONTEL_FIELDS_" << package << "_ALL_HPP\n\n";
    for (const std::string& n : names) fields << "#include \"" << package << "/" << n << "_fields.hpp\"\n";
    fields << "#include \"" << package << "/wire_types.hpp\"\n\n#endif\n";
    Write(out_dir + "/" + package + "/fields_all.hpp", fields.str());
  } catch (const std::exception& e) {
    std::cerr << "lcm_check_gen: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
