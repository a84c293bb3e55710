#include "frontel/map_model/ply.h"

#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace frontel::map {
namespace {

const char* const kFloatFields[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z", "radius"};

size_t TypeBytes(const std::string& type) {
  static const std::map<std::string, size_t> sizes = {
      {"char", 1},  {"uchar", 1},  {"int8", 1},    {"uint8", 1},  {"short", 2},   {"ushort", 2},
      {"int16", 2}, {"uint16", 2}, {"int", 4},     {"uint", 4},   {"int32", 4},   {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  const auto it = sizes.find(type);
  if (it == sizes.end()) throw std::runtime_error("PLY: unsupported property type '" + type + "'");
  return it->second;
}

double ReadBinary(const std::string& type, const char* p) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    return static_cast<double>(v);
  };
  if (type == "char" || type == "int8") return get(int8_t{});
  if (type == "uchar" || type == "uint8") return get(uint8_t{});
  if (type == "short" || type == "int16") return get(int16_t{});
  if (type == "ushort" || type == "uint16") return get(uint16_t{});
  if (type == "int" || type == "int32") return get(int32_t{});
  if (type == "uint" || type == "uint32") return get(uint32_t{});
  if (type == "float" || type == "float32") return get(float{});
  return get(double{});
}

}  // namespace

void WritePly(const std::vector<PlyElement>& elements, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot create " + path);
  out << "ply\nformat binary_little_endian 1.0\ncomment frontel-map export: surfels (frontel 0) and frontels (1)\n"
      << "element vertex " << elements.size() << "\n";
  for (const char* f : kFloatFields) out << "property float " << f << "\n";
  out << "property uchar frontel\nend_header\n";
  for (const PlyElement& p : elements) {
    const Element& e = p.element;
    const float values[7] = {e.position_W.x(), e.position_W.y(), e.position_W.z(), e.normal_W.x(),
                             e.normal_W.y(),   e.normal_W.z(),   e.radius_m};
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
    const uint8_t flag = p.frontel ? 1 : 0;
    out.write(reinterpret_cast<const char*>(&flag), 1);
  }
  if (!out) throw std::runtime_error("cannot write " + path);
}

void WritePly(const MapStore& store, const std::string& path) {
  std::vector<PlyElement> all;
  for (const auto& [key, block] : store.blocks()) {
    for (const Element& e : block.surfels) all.push_back({e, false});
    for (const Element& e : block.frontels) all.push_back({e, true});
  }
  WritePly(all, path);
}

std::vector<PlyElement> ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  if (!std::getline(in, line) || line != "ply") throw std::runtime_error(path + ": not a PLY file");
  std::string format;
  size_t count = 0;
  bool in_vertex = false, seen_vertex = false;
  std::vector<std::pair<std::string, std::string>> properties;  // (type, name) of vertex
  while (std::getline(in, line)) {
    if (line == "end_header") break;
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "format") {
      words >> format;
    } else if (word == "element") {
      std::string name;
      words >> name;
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (seen_vertex || !(words >> count)) throw std::runtime_error(path + ": bad vertex element line");
        seen_vertex = true;
      } else if (!seen_vertex) {
        throw std::runtime_error(path + ": elements before vertex are not supported");
      }
    } else if (word == "property" && in_vertex) {
      std::string type, name;
      words >> type >> name;
      if (type == "list") throw std::runtime_error(path + ": list properties in vertex are not supported");
      TypeBytes(type);
      properties.emplace_back(type, name);
    }
  }
  if (line != "end_header") throw std::runtime_error(path + ": no end_header");
  if (format != "binary_little_endian" && format != "ascii") throw std::runtime_error(path + ": format '" + format + "' not supported");
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < properties.size(); ++i) index[properties[i].second] = i;
  for (const char* f : kFloatFields) {
    if (!index.count(f)) throw std::runtime_error(path + ": no vertex property '" + f + "'");
  }
  if (!index.count("frontel")) throw std::runtime_error(path + ": no vertex property 'frontel'");
  size_t record_bytes = 0;
  std::vector<size_t> offsets;
  for (const auto& [type, name] : properties) {
    offsets.push_back(record_bytes);
    record_bytes += TypeBytes(type);
  }
  if (count > (size_t{1} << 31)) throw std::runtime_error(path + ": vertex count too large");

  std::vector<PlyElement> elements;
  elements.reserve(count);
  std::vector<double> values(properties.size());
  std::vector<char> record(record_bytes);
  for (size_t n = 0; n < count; ++n) {
    if (format == "ascii") {
      for (double& v : values) {
        if (!(in >> v)) throw std::runtime_error(path + ": truncated at vertex " + std::to_string(n));
      }
    } else {
      if (!in.read(record.data(), static_cast<std::streamsize>(record_bytes))) {
        throw std::runtime_error(path + ": truncated at vertex " + std::to_string(n));
      }
      for (size_t i = 0; i < properties.size(); ++i) values[i] = ReadBinary(properties[i].first, record.data() + offsets[i]);
    }
    auto v = [&](const char* name) { return static_cast<float>(values[index[name]]); };
    PlyElement p;
    p.element.position_W = {v("x"), v("y"), v("z")};
    p.element.normal_W = {v("normal_x"), v("normal_y"), v("normal_z")};
    p.element.radius_m = v("radius");
    p.frontel = values[index["frontel"]] != 0;
    elements.push_back(p);
  }
  return elements;
}

}  // namespace frontel::map
