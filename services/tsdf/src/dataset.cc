#include "frontel/tsdf/dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace frontel::tsdf {
namespace {

// A trajectory rotation further than this from orthonormal is rejected.
constexpr double kRotationTolerance = 1e-3;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

double JsonNumber(const std::string& text, const std::string& key, const std::string& path) {
  const std::regex pattern("\"" + key + "\"\\s*:\\s*([-+0-9.eE]+)");
  std::smatch m;
  if (!std::regex_search(text, m, pattern)) throw std::runtime_error(path + ": no \"" + key + "\"");
  return std::stod(m[1]);
}

}  // namespace

Dataset LoadOpen3dDataset(const std::string& dir) {
  namespace fs = std::filesystem;
  Dataset dataset;
  const std::string intrinsics_path = dir + "/camera_intrinsics.json";
  const std::string json = ReadFile(intrinsics_path);
  dataset.camera.width = static_cast<int>(JsonNumber(json, "width", intrinsics_path));
  dataset.camera.height = static_cast<int>(JsonNumber(json, "height", intrinsics_path));
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"intrinsic_matrix\"\\s*:\\s*\\[([^\\]]*)\\]")))
    throw std::runtime_error(intrinsics_path + ": no \"intrinsic_matrix\"");
  std::vector<double> k;
  std::string list = m[1];
  std::replace(list.begin(), list.end(), ',', ' ');
  std::istringstream values(list);
  for (double v; values >> v;) k.push_back(v);
  if (k.size() != 9) throw std::runtime_error(intrinsics_path + ": intrinsic_matrix needs 9 numbers");
  // Open3D writes the matrix column-major.
  dataset.camera.fx = k[0];
  dataset.camera.fy = k[4];
  dataset.camera.cx = k[6];
  dataset.camera.cy = k[7];
  dataset.camera.min_range_m = 0.0;
  dataset.camera.max_range_m = 3.0;  // Open3D's default depth_trunc
  try {
    dataset.camera.Validate();
  } catch (const std::invalid_argument& error) {
    throw std::runtime_error(intrinsics_path + ": " + error.what());
  }

  std::vector<std::string> depth_files;
  const fs::path depth_dir = fs::path(dir) / "depth";
  if (!fs::is_directory(depth_dir)) throw std::runtime_error("no depth folder " + depth_dir.string());
  for (const auto& entry : fs::directory_iterator(depth_dir))
    if (entry.path().extension() == ".png") depth_files.push_back(entry.path().string());
  std::sort(depth_files.begin(), depth_files.end());

  const std::string log_path = dir + "/trajectory.log";
  std::ifstream log(log_path);
  if (!log) throw std::runtime_error("cannot read " + log_path);
  std::string line;
  int line_no = 0;
  while (std::getline(log, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    Eigen::Matrix4d X;
    for (int r = 0; r < 4; ++r) {
      if (!std::getline(log, line))
        throw std::runtime_error(log_path + ":" + std::to_string(line_no) + ": truncated pose");
      ++line_no;
      std::istringstream row(line);
      for (int c = 0; c < 4; ++c)
        if (!(row >> X(r, c)))
          throw std::runtime_error(log_path + ":" + std::to_string(line_no) + ": bad matrix row");
    }
    const Eigen::Matrix3d R = X.topLeftCorner<3, 3>();
    if (!X.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > kRotationTolerance ||
        (X.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > kRotationTolerance)
      throw std::runtime_error(log_path + ":" + std::to_string(line_no) + ": not a finite rigid transform");
    DatasetFrame frame;
    frame.X_WC.matrix() = X;
    frame.X_WC.matrix().row(3) << 0, 0, 0, 1;
    dataset.frames.push_back(frame);
  }
  if (dataset.frames.size() != depth_files.size())
    throw std::runtime_error(log_path + ": " + std::to_string(dataset.frames.size()) + " poses for " +
                             std::to_string(depth_files.size()) + " depth images");
  for (size_t i = 0; i < depth_files.size(); ++i) dataset.frames[i].depth_path = depth_files[i];
  return dataset;
}

void WritePly(const std::string& path, const std::vector<Element>& elements, double voxel_m) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << "ply\nformat binary_little_endian 1.0\ncomment frontel-tsdf elements, world frame, m\n"
      << "element vertex " << elements.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\nproperty float radius\nend_header\n";
  const float radius = static_cast<float>(ElementRadius(voxel_m));
  for (const Element& e : elements) {
    const Eigen::Vector3f p = ((e.k.cast<double>().array() + 0.5) * voxel_m).cast<float>();
    const float record[7] = {p.x(), p.y(), p.z(), e.n_W.x(), e.n_W.y(), e.n_W.z(), radius};
    out.write(reinterpret_cast<const char*>(record), sizeof(record));
  }
  if (!out) throw std::runtime_error("failed writing " + path);
}

}  // namespace frontel::tsdf
