#pragma once
// The simulated depth camera: renders the true scene (scene.h) from a camera
// pose with headless EGL + OpenGL 4.5 core (shaders/sim_depth.{vert,frag})
// into a float target and reads it back. Output: depth z along the optical
// axis in metres (CV_32FC1, height x width), 0 where nothing is within the
// camera's [min_range_m, max_range_m]. Exact for the pinhole model of
// frontel::PinholeCamera (pixel (0, 0) centred at u = v = 0).

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/config.h"
#include "frontel/sim_world/scene.h"

namespace frontel::gl {
class EglContext;
class GlProgram;
}  // namespace frontel::gl

namespace frontel::sim {

struct DepthRendererParams {
  std::string shader_dir;      ///< "" = FindShaderDir()
  double near_plane_m = 0.02;  ///< GL near clip: nearer geometry is not seen at all
  double far_plane_m = 50.0;   ///< GL far clip
  bool allow_software = true;  ///< accept llvmpipe when no GPU is found
  template <class V>
  void Visit(V& v) {
    v("shader_dir", shader_dir,
      "GLSL folder (empty: $FRONTEL_SHADER_DIR, ./shaders, or shaders/ above the program)");
    v("near_plane_m", near_plane_m, "GL near clip plane, m (geometry nearer is invisible; keep < min range)",
      config::Positive<double>());
    v("far_plane_m", far_plane_m, "GL far clip plane, m (keep > max range)", config::Positive<double>());
    v("allow_software", allow_software, "accept a software renderer (llvmpipe) when no GPU is found");
  }
};


/// One GL pass: owns its context, program, FBO (R32F colour = z, 32-bit float
/// depth buffer) and the scene's vertex buffers. Use from one thread.
class DepthRenderer {
 public:
  /// Throws std::invalid_argument for a bad camera or params, and
  /// std::runtime_error for EGL/GL/shader failures (with the driver log).
  explicit DepthRenderer(const PinholeCamera& camera, const DepthRendererParams& params = {});
  ~DepthRenderer();
  DepthRenderer(const DepthRenderer&) = delete;
  DepthRenderer& operator=(const DepthRenderer&) = delete;

  /// Uploads every object's mesh (replacing the previous scene).
  void SetScene(const Scene& scene);
  /// Moves object `index` (as in Scene::objects) to X_WO.
  void SetObjectPose(size_t index, const Eigen::Isometry3d& X_WO);

  /// Depth image seen from camera pose X_WC (CV_32FC1, metres, 0 = no return).
  cv::Mat Render(const Eigen::Isometry3d& X_WC);

  const PinholeCamera& camera() const { return camera_; }
  /// GL renderer, version and EGL platform, for start-up logs.
  std::string device_description() const;
  bool hardware() const;

  /// The OpenGL clip matrix (column-major use) mapping p_C (x right, y down,
  /// z forward) so that pixel centre (u, v) lands on window (u + ½, v + ½);
  /// row v of the read-back is image row v (no flip).
  static Eigen::Matrix4d ClipFromCamera(const PinholeCamera& camera, double near_m, double far_m);

 private:
  struct GpuMesh {
    unsigned vertex_array = 0, vertex_buffer = 0, index_buffer = 0;
    int index_count = 0;
    Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  };
  void ReleaseScene();

  PinholeCamera camera_;
  DepthRendererParams params_;
  std::unique_ptr<gl::EglContext> context_;
  std::unique_ptr<gl::GlProgram> program_;
  unsigned framebuffer_ = 0, color_target_ = 0, depth_target_ = 0;
  int uniform_X_CO_ = -1, uniform_clip_from_C_ = -1, uniform_min_range_ = -1, uniform_max_range_ = -1;
  std::vector<GpuMesh> meshes_;
};

}  // namespace frontel::sim
