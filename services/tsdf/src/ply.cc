#include "frontel/tsdf/ply.h"

#include <fstream>
#include <stdexcept>

namespace frontel::tsdf {

void WritePly(const std::string& path, const std::vector<map::Element>& elements) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << "ply\nformat binary_little_endian 1.0\ncomment frontel-tsdf elements, world frame, m\n"
      << "element vertex " << elements.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\nproperty float radius\nend_header\n";
  for (const map::Element& e : elements) {
    const Eigen::Vector3f& p = e.position_W;
    const float record[7] = {p.x(), p.y(), p.z(), e.normal_W.x(), e.normal_W.y(), e.normal_W.z(), e.radius_m};
    out.write(reinterpret_cast<const char*>(record), sizeof(record));
  }
  if (!out) throw std::runtime_error("failed writing " + path);
}

}  // namespace frontel::tsdf
