#include "frontel/common/dataset.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace frontel {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void Fail(const std::string& where, const std::string& what) {
  throw std::runtime_error(where + ": " + what);
}

// Max time between a TUM depth frame and its ground-truth pose (the TUM tools' default).
constexpr double kTumMaxAssociationGapS = 0.02;

}  // namespace

Dataset LoadOpen3dDataset(const std::string& folder) {
  Dataset dataset;
  dataset.layout = "open3d";
  const std::string intrinsics_path = folder + "/camera_intrinsics.json";
  try {
    // JSON is YAML: yaml-cpp reads it.
    const YAML::Node json = YAML::LoadFile(intrinsics_path);
    const YAML::Node k = json["intrinsic_matrix"];  // column-major 3x3
    if (!k.IsSequence() || k.size() != 9) Fail(intrinsics_path, "intrinsic_matrix must have 9 numbers");
    dataset.camera.width = json["width"].as<int>();
    dataset.camera.height = json["height"].as<int>();
    dataset.camera.fx = k[0].as<double>();
    dataset.camera.fy = k[4].as<double>();
    dataset.camera.cx = k[6].as<double>();
    dataset.camera.cy = k[7].as<double>();
  } catch (const YAML::Exception& e) {
    Fail(intrinsics_path, e.what());
  }
  dataset.camera.min_range_m = 0.1;
  dataset.camera.max_range_m = 10.0;
  dataset.camera.Validate();

  std::vector<std::string> depth_files;
  if (!fs::is_directory(folder + "/depth")) Fail(folder, "no depth/ folder");
  for (const auto& entry : fs::directory_iterator(folder + "/depth")) {
    if (entry.path().extension() == ".png") depth_files.push_back(entry.path().string());
  }
  std::sort(depth_files.begin(), depth_files.end());

  const std::string log_path = folder + "/trajectory.log";
  std::ifstream log(log_path);
  if (!log) Fail(log_path, "cannot open");
  std::string header;
  int line = 0;
  while (std::getline(log, header)) {
    ++line;
    if (header.find_first_not_of(" \t\r") == std::string::npos) continue;
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r) {
      std::string row;
      ++line;
      if (!std::getline(log, row)) Fail(log_path, "truncated matrix at line " + std::to_string(line));
      std::istringstream in(row);
      for (int c = 0; c < 4; ++c) {
        if (!(in >> M(r, c))) Fail(log_path, "line " + std::to_string(line) + " is not 4 numbers");
      }
    }
    if (!M.allFinite() || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-6 ||
        std::abs(M.topLeftCorner<3, 3>().determinant() - 1.0) > 1e-3) {
      Fail(log_path, "matrix ending at line " + std::to_string(line) + " is not a rigid transform");
    }
    DatasetFrame frame;
    frame.X_WC.matrix() = M;
    frame.timestamp_s = static_cast<double>(dataset.frames.size()) / 30.0;
    dataset.frames.push_back(frame);
  }
  if (dataset.frames.size() != depth_files.size()) {
    Fail(folder, std::to_string(depth_files.size()) + " depth images but " +
                     std::to_string(dataset.frames.size()) + " poses in trajectory.log");
  }
  for (size_t i = 0; i < depth_files.size(); ++i) dataset.frames[i].depth_path = depth_files[i];
  return dataset;
}

Dataset LoadTumDataset(const std::string& folder, const PinholeCamera& camera) {
  Dataset dataset;
  dataset.layout = "tum";
  dataset.camera = camera;
  dataset.camera.Validate();
  dataset.depth_unit_m = 1.0f / 5000.0f;

  auto read_lines = [](const std::string& path) {
    std::ifstream in(path);
    if (!in) Fail(path, "cannot open");
    std::vector<std::pair<int, std::string>> lines;
    std::string text;
    for (int n = 1; std::getline(in, text); ++n) {
      if (text.empty() || text[0] == '#') continue;
      lines.emplace_back(n, text);
    }
    return lines;
  };
  std::map<double, Eigen::Isometry3d> poses;
  const std::string gt_path = folder + "/groundtruth.txt";
  for (const auto& [n, text] : read_lines(gt_path)) {
    std::istringstream in(text);
    double t, tx, ty, tz, qx, qy, qz, qw;
    if (!(in >> t >> tx >> ty >> tz >> qx >> qy >> qz >> qw))
      Fail(gt_path, "line " + std::to_string(n) + " is not 8 numbers");
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (std::abs(q.norm() - 1.0) > 1e-3)
      Fail(gt_path, "line " + std::to_string(n) + ": quaternion is not unit length");
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = q.normalized().toRotationMatrix();
    X.translation() = Eigen::Vector3d(tx, ty, tz);
    poses[t] = X;
  }
  if (poses.empty()) Fail(gt_path, "no poses");
  const std::string depth_path = folder + "/depth.txt";
  for (const auto& [n, text] : read_lines(depth_path)) {
    std::istringstream in(text);
    double t;
    std::string file;
    if (!(in >> t >> file)) Fail(depth_path, "line " + std::to_string(n) + " is not 'timestamp file'");
    auto best = poses.lower_bound(t);
    if (best == poses.end() || (best != poses.begin() && t - std::prev(best)->first < best->first - t))
      --best;
    if (std::abs(best->first - t) > kTumMaxAssociationGapS) continue;  // no ground truth for this frame
    dataset.frames.push_back({folder + "/" + file, best->second, t});
  }
  if (dataset.frames.empty()) Fail(folder, "no depth frame has a ground-truth pose");
  return dataset;
}

Dataset LoadDataset(const std::string& folder, const PinholeCamera& tum_camera) {
  if (fs::exists(folder + "/trajectory.log")) return LoadOpen3dDataset(folder);
  if (fs::exists(folder + "/depth.txt") && fs::exists(folder + "/groundtruth.txt"))
    return LoadTumDataset(folder, tum_camera);
  throw std::runtime_error(
      folder + ": neither an Open3D (trajectory.log) nor a TUM (depth.txt, groundtruth.txt) dataset");
}

}  // namespace frontel
