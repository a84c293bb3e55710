#include "frontel/scorer/map_render.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "frontel/common/geometry.h"
#include "frontel/scorer/cpu_splatter.h"

namespace frontel::scorer {
namespace {

bool NearSphere(const Eigen::Vector3d& p, const std::vector<Sphere>& spheres) {
  for (const auto& s : spheres) {
    if ((p - s.center_W).norm() <= s.radius_m + kMapFrontelMarginM) return true;
  }
  return false;
}

}  // namespace

void WriteMapPng(const std::vector<DiskBlock>& blocks, const std::vector<Sphere>& spheres, int width,
                 int height, int threads, const std::string& file) {
  if (spheres.empty()) throw std::invalid_argument("WriteMapPng: no spheres to frame");
  if (width < 2 || height < 2) {
    throw std::invalid_argument("WriteMapPng: image " + std::to_string(width) + "x" + std::to_string(height));
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double spread = 0;
  for (const auto& s : spheres) centroid += s.center_W / static_cast<double>(spheres.size());
  for (const auto& s : spheres) spread = std::max(spread, (s.center_W - centroid).norm() + s.radius_m);
  // From behind the arm base side, above: the view of the paper's Fig. 6.
  const Eigen::Vector3d eye =
      centroid + Eigen::Vector3d(-0.55, -0.45, 0.7).normalized() * (1.0 + 2.2 * spread);
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = width / (2 * std::tan(25.0 * M_PI / 180));
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  camera.min_range_m = 0.05;
  camera.max_range_m = 20;
  std::vector<DiskBlock> kept;
  kept.reserve(blocks.size());
  for (const auto& block : blocks) {
    DiskBlock b;
    b.key = block.key;
    for (const auto& d : block.disks) {
      if (!d.frontel || NearSphere(d.p_W.cast<double>(), spheres)) b.disks.push_back(d);
    }
    if (b.disks.empty()) continue;
    ComputeBounds(&b);
    kept.push_back(std::move(b));
  }
  View view;
  view.X_WC = LookAt(eye, centroid);
  view.volume_center_W = centroid;
  view.volume_size_m = 1000;  // nothing clipped
  const CpuSplatter splatter(camera, threads);
  const ViewImage image = splatter.Render(kept, view, true);
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  auto point = [&](int u, int v) {
    return camera.Unproject(u, v, std::abs(image.o[static_cast<size_t>(v * width + u)]));
  };
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.5, -1).normalized();
  for (int v = 0; v + 1 < height; ++v) {
    for (int u = 0; u + 1 < width; ++u) {
      const float o = image.o[static_cast<size_t>(v * width + u)];
      if (o == 0) continue;
      double shade = 0.7;
      const float o_right = image.o[static_cast<size_t>(v * width + u + 1)];
      const float o_down = image.o[static_cast<size_t>((v + 1) * width + u)];
      if (o_right != 0 && o_down != 0) {
        const Eigen::Vector3d p = point(u, v);
        Eigen::Vector3d n = (point(u + 1, v) - p).cross(point(u, v + 1) - p);
        if (n.norm() > 0) shade = 0.35 + 0.65 * std::abs(n.normalized().dot(light));
      }
      const auto grey = static_cast<uchar>(40 + 200 * shade);
      const cv::Vec3b colour =
          o > 0 ? cv::Vec3b(grey, grey, grey)
                : cv::Vec3b(static_cast<uchar>(20 * shade), static_cast<uchar>(130 * shade + 40),
                            static_cast<uchar>(255 * shade));
      out.at<cv::Vec3b>(v, u) = colour;
    }
  }
  if (!cv::imwrite(file, out)) throw std::runtime_error("WriteMapPng: cannot write " + file);
}

}  // namespace frontel::scorer
