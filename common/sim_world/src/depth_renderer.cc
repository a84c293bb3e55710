#include "frontel/sim_world/depth_renderer.h"

#include <stdexcept>

#include "frontel/gl/gl_context.h"
#include "frontel/gl/gl_headers.h"

namespace frontel::sim {

Eigen::Matrix4d DepthRenderer::ClipFromCamera(const PinholeCamera& c, double n, double f) {
  // x_ndc = 2 (u + ½) / W - 1 with u = fx x/z + cx; y likewise with v, so
  // image row v is window row v (GL's y-up turns the read-back top-down).
  // w_clip = z: the camera looks along +z, not GL's -z.
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * c.fx / c.width;
  P(0, 2) = 2 * (c.cx + 0.5) / c.width - 1;
  P(1, 1) = 2 * c.fy / c.height;
  P(1, 2) = 2 * (c.cy + 0.5) / c.height - 1;
  P(2, 2) = (f + n) / (f - n);
  P(2, 3) = -2 * f * n / (f - n);
  P(3, 2) = 1;
  return P;
}

DepthRenderer::DepthRenderer(const PinholeCamera& camera, const DepthRendererParams& params)
    : camera_(camera), params_(params) {
  camera_.Validate();
  if (!(params.near_plane_m > 0 && params.near_plane_m < params.far_plane_m)) {
    throw std::invalid_argument("DepthRenderer: need 0 < near_plane_m < far_plane_m");
  }
  if (params.near_plane_m > camera.min_range_m || params.far_plane_m < camera.max_range_m) {
    throw std::invalid_argument("DepthRenderer: the clip planes must enclose the camera's range");
  }
  context_ = std::make_unique<gl::EglContext>(params.allow_software);
  program_ =
      std::make_unique<gl::GlProgram>(gl::FindShaderDir(params.shader_dir), "sim_depth.vert", "sim_depth.frag");
  uniform_X_CO_ = program_->Uniform("X_CO");
  uniform_clip_from_C_ = program_->Uniform("clip_from_C");
  uniform_min_range_ = program_->Uniform("min_range_m");
  uniform_max_range_ = program_->Uniform("max_range_m");

  FRONTEL_GL(glCreateFramebuffers(1, &framebuffer_));
  FRONTEL_GL(glCreateRenderbuffers(1, &color_target_));
  FRONTEL_GL(glNamedRenderbufferStorage(color_target_, GL_R32F, camera_.width, camera_.height));
  FRONTEL_GL(glCreateRenderbuffers(1, &depth_target_));
  FRONTEL_GL(glNamedRenderbufferStorage(depth_target_, GL_DEPTH_COMPONENT32F, camera_.width, camera_.height));
  FRONTEL_GL(
      glNamedFramebufferRenderbuffer(framebuffer_, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_target_));
  FRONTEL_GL(
      glNamedFramebufferRenderbuffer(framebuffer_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_target_));
  const GLenum status = glCheckNamedFramebufferStatus(framebuffer_, GL_FRAMEBUFFER);
  gl::CheckGl("glCheckNamedFramebufferStatus", __FILE__, __LINE__);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("GL: depth framebuffer incomplete (status " + std::to_string(status) + ")");
  }
}

DepthRenderer::~DepthRenderer() {
  if (!context_) return;
  try {
    context_->MakeCurrent();
  } catch (const std::runtime_error&) {
    return;  // the context is gone; destroying it frees its objects anyway
  }
  ReleaseScene();
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteRenderbuffers(1, &color_target_);
  glDeleteRenderbuffers(1, &depth_target_);
  program_.reset();
}

void DepthRenderer::ReleaseScene() {
  for (auto& m : meshes_) {
    glDeleteVertexArrays(1, &m.vertex_array);
    glDeleteBuffers(1, &m.vertex_buffer);
    glDeleteBuffers(1, &m.index_buffer);
  }
  meshes_.clear();
}

void DepthRenderer::SetScene(const Scene& scene) {
  context_->MakeCurrent();
  ReleaseScene();
  for (const auto& object : scene.objects) {
    GpuMesh m;
    m.X_WO = object.X_WO;
    m.index_count = static_cast<int>(3 * object.mesh.triangles.size());
    meshes_.push_back(m);
    GpuMesh& g = meshes_.back();
    static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float) && sizeof(Eigen::Vector3i) == 3 * sizeof(int));
    FRONTEL_GL(glCreateVertexArrays(1, &g.vertex_array));
    FRONTEL_GL(glCreateBuffers(1, &g.vertex_buffer));
    FRONTEL_GL(glCreateBuffers(1, &g.index_buffer));
    if (g.index_count == 0) continue;
    FRONTEL_GL(glNamedBufferStorage(g.vertex_buffer, object.mesh.vertices.size() * sizeof(Eigen::Vector3f),
                                    object.mesh.vertices.data(), 0));
    FRONTEL_GL(glNamedBufferStorage(g.index_buffer, object.mesh.triangles.size() * sizeof(Eigen::Vector3i),
                                    object.mesh.triangles.data(), 0));
    FRONTEL_GL(glVertexArrayVertexBuffer(g.vertex_array, 0, g.vertex_buffer, 0, sizeof(Eigen::Vector3f)));
    FRONTEL_GL(glVertexArrayElementBuffer(g.vertex_array, g.index_buffer));
    FRONTEL_GL(glEnableVertexArrayAttrib(g.vertex_array, 0));
    FRONTEL_GL(glVertexArrayAttribFormat(g.vertex_array, 0, 3, GL_FLOAT, GL_FALSE, 0));
    FRONTEL_GL(glVertexArrayAttribBinding(g.vertex_array, 0, 0));
  }
}

void DepthRenderer::SetObjectPose(size_t index, const Eigen::Isometry3d& X_WO) {
  if (index >= meshes_.size())
    throw std::out_of_range("DepthRenderer::SetObjectPose: no object " + std::to_string(index));
  meshes_[index].X_WO = X_WO;
}

cv::Mat DepthRenderer::Render(const Eigen::Isometry3d& X_WC) {
  context_->MakeCurrent();
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  const Eigen::Matrix4f clip_from_C =
      ClipFromCamera(camera_, params_.near_plane_m, params_.far_plane_m).cast<float>();
  FRONTEL_GL(glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_));
  FRONTEL_GL(glViewport(0, 0, camera_.width, camera_.height));
  FRONTEL_GL(glEnable(GL_DEPTH_TEST));
  FRONTEL_GL(glDepthFunc(GL_LESS));
  FRONTEL_GL(glDisable(GL_CULL_FACE));  // depth sees both sides: open meshes stay visible
  const float no_return = 0.0f, far_depth = 1.0f;
  FRONTEL_GL(glClearNamedFramebufferfv(framebuffer_, GL_COLOR, 0, &no_return));
  FRONTEL_GL(glClearNamedFramebufferfv(framebuffer_, GL_DEPTH, 0, &far_depth));
  program_->Use();
  FRONTEL_GL(glUniformMatrix4fv(uniform_clip_from_C_, 1, GL_FALSE, clip_from_C.data()));
  FRONTEL_GL(glUniform1f(uniform_min_range_, static_cast<float>(camera_.min_range_m)));
  FRONTEL_GL(glUniform1f(uniform_max_range_, static_cast<float>(camera_.max_range_m)));
  for (const auto& m : meshes_) {
    if (m.index_count == 0) continue;
    // X_CO composed in double on the CPU: float on the GPU only sees the
    // camera-relative transform, so large world coordinates lose nothing.
    const Eigen::Matrix4f X_CO = (X_CW * m.X_WO).matrix().cast<float>();
    FRONTEL_GL(glUniformMatrix4fv(uniform_X_CO_, 1, GL_FALSE, X_CO.data()));
    FRONTEL_GL(glBindVertexArray(m.vertex_array));
    FRONTEL_GL(glDrawElements(GL_TRIANGLES, m.index_count, GL_UNSIGNED_INT, nullptr));
  }
  FRONTEL_GL(glBindVertexArray(0));
  cv::Mat depth(camera_.height, camera_.width, CV_32FC1);
  FRONTEL_GL(glPixelStorei(GL_PACK_ALIGNMENT, 4));
  FRONTEL_GL(glReadBuffer(GL_COLOR_ATTACHMENT0));
  FRONTEL_GL(glReadPixels(0, 0, camera_.width, camera_.height, GL_RED, GL_FLOAT, depth.data));
  FRONTEL_GL(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  return depth;
}

std::string DepthRenderer::device_description() const { return context_->description(); }
bool DepthRenderer::hardware() const { return context_->hardware(); }

}  // namespace frontel::sim
