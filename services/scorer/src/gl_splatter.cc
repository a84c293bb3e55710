#include "frontel/scorer/gl_splatter.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>

#include "frontel/common/gain.h"
#include "frontel/gl/gl_context.h"
#include "frontel/gl/gl_headers.h"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/roll_groups.h"

namespace frontel::scorer {
namespace {

// The same near clip as CpuSplatter; both cull with BlockCuller.
constexpr double kNearClipM = 1e-3;
// gl_FragDepth = z * kDepthScale: linear, exact in float (a power of two);
// hits beyond 1/kDepthScale m are beyond any sensor's range and only occlude each other.
constexpr float kDepthScale = 1.0f / 1024.0f;
// scorer_reduce.comp: one work group per kReduceTilePx x kReduceTilePx pixels.
constexpr int kReduceTilePx = 64;
// GlSplatter::UploadStorage: a buffer bound elsewhere (indirect commands) or later.
constexpr unsigned kNoBinding = ~0u;

// One disk in the vertex buffer (scorer_disk.glsl attributes 0-3).
struct GpuDisk {
  float p_W[3];
  float radius_m;
  float n_W[3];
  float kind;  // 1 frontel, 0 surfel
};
static_assert(sizeof(GpuDisk) == 32);

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

void SetDiskFormat(unsigned vertex_array, unsigned buffer, unsigned divisor) {
  FRONTEL_GL(glVertexArrayVertexBuffer(vertex_array, 0, buffer, 0, sizeof(GpuDisk)));
  FRONTEL_GL(glVertexArrayBindingDivisor(vertex_array, 0, divisor));
  const struct {
    unsigned location, size, offset;
  } attributes[] = {{0, 3, offsetof(GpuDisk, p_W)},
                    {1, 1, offsetof(GpuDisk, radius_m)},
                    {2, 3, offsetof(GpuDisk, n_W)},
                    {3, 1, offsetof(GpuDisk, kind)}};
  for (const auto& a : attributes) {
    FRONTEL_GL(glEnableVertexArrayAttrib(vertex_array, a.location));
    FRONTEL_GL(glVertexArrayAttribFormat(vertex_array, a.location, static_cast<GLint>(a.size), GL_FLOAT,
                                         GL_FALSE, a.offset));
    FRONTEL_GL(glVertexArrayAttribBinding(vertex_array, a.location, 0));
  }
}

}  // namespace

GlSplatter::GlSplatter(const PinholeCamera& camera, const GlSplatterParams& params) : params_(params) {
  camera.Validate();
  if (params_.views_per_batch < 1 || params_.views_per_batch > 256) {
    throw std::invalid_argument("GlSplatter: views_per_batch must be in [1, 256]");
  }
  if (!(params_.max_point_px >= 0)) throw std::invalid_argument("GlSplatter: max_point_px must be >= 0");
  context_ = std::make_unique<gl::EglContext>(params_.allow_software);
  CheckCapabilities();
  const std::string dir = gl::FindShaderDir(params_.shader_dir);
  points_ = std::make_unique<gl::GlProgram>(dir, "scorer_points.vert", "scorer_disk.frag");
  quads_ = std::make_unique<gl::GlProgram>(dir, "scorer_quads.vert", "scorer_disk.frag");
  reduce_ = std::make_unique<gl::GlProgram>(dir, "scorer_reduce.comp");
  sum_ = std::make_unique<gl::GlProgram>(dir, "scorer_sum.comp");
  FRONTEL_GL(glCreateBuffers(1, &disk_buffer_));
  FRONTEL_GL(glCreateVertexArrays(1, &point_array_));
  FRONTEL_GL(glCreateVertexArrays(1, &quad_array_));
  SetDiskFormat(point_array_, disk_buffer_, 0);
  SetDiskFormat(quad_array_, disk_buffer_, 1);
  for (unsigned* b : {&renders_, &draw_renders_, &indirect_, &outputs_, &partials_, &gains_, &lookups_}) {
    FRONTEL_GL(glCreateBuffers(1, b));
  }
  SetCamera(camera);
}

GlSplatter::~GlSplatter() {
  if (!context_) return;
  try {
    context_->MakeCurrent();
  } catch (const std::runtime_error&) {
    return;  // the context is gone; destroying it frees its objects anyway
  }
  ReleaseTargets();
  ReleaseMap();
  glDeleteVertexArrays(1, &point_array_);
  glDeleteVertexArrays(1, &quad_array_);
  glDeleteBuffers(1, &disk_buffer_);
  for (unsigned* b : {&renders_, &draw_renders_, &indirect_, &outputs_, &partials_, &gains_, &lookups_}) {
    glDeleteBuffers(1, b);
  }
  points_.reset();
  quads_.reset();
  reduce_.reset();
  sum_.reset();
}

void GlSplatter::CheckCapabilities() const {
  GLint count = 0;
  FRONTEL_GL(glGetIntegerv(GL_NUM_EXTENSIONS, &count));
  auto has = [&](const char* name) {
    for (GLint i = 0; i < count; ++i) {
      const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
      if (e != nullptr && std::strcmp(e, name) == 0) return true;
    }
    return false;
  };
  for (const char* needed : {"GL_ARB_shader_draw_parameters", "GL_ARB_shader_viewport_layer_array"}) {
    if (!has(needed)) {
      throw std::runtime_error(std::string("GL: the scorer's gl backend needs ") + needed + ", which " +
                               context_->renderer() + " lacks");
    }
  }
  GLint vertex_blocks = 0;
  FRONTEL_GL(glGetIntegerv(GL_MAX_VERTEX_SHADER_STORAGE_BLOCKS, &vertex_blocks));
  if (vertex_blocks < 2) {
    throw std::runtime_error("GL: the scorer's gl backend needs 2 shader storage blocks in the vertex stage; " +
                             context_->renderer() + " offers " + std::to_string(vertex_blocks));
  }
}

void GlSplatter::ReleaseTargets() {
  if (framebuffer_ != 0) glDeleteFramebuffers(1, &framebuffer_);
  if (layers_ != 0) glDeleteTextures(1, &layers_);
  if (depth_ != 0) glDeleteTextures(1, &depth_);
  layers_ = depth_ = framebuffer_ = 0;
  target_w_ = target_h_ = 0;
}

void GlSplatter::ReleaseMap() {
  blocks_.clear();
  uploaded_ = false;
  uploaded_version_ = -1;
}

void GlSplatter::SetCamera(const PinholeCamera& camera) {
  camera.Validate();
  context_->MakeCurrent();
  camera_ = camera;
  // As CpuSplatter: the image corner is the worst case of eq. 10 (a roll
  // group's big image needs no more: rolls keep each ray's angle to the axis).
  sprite_scale_ = 1.0 / std::cos(camera_.HalfFovDiagonal());
  uploaded_roll_keys_.clear();  // lookups depend on the camera
  EnsureTargets(camera_.width, camera_.height);
  tiles_x_ = (camera_.width + kReduceTilePx - 1) / kReduceTilePx;
  tiles_y_ = (camera_.height + kReduceTilePx - 1) / kReduceTilePx;
  for (const gl::GlProgram* p : {points_.get(), quads_.get()}) {
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("sprite_scale"), static_cast<float>(sprite_scale_)));
    FRONTEL_GL(
        glProgramUniform1f(p->id(), p->Uniform("min_range_m"), static_cast<float>(camera_.min_range_m)));
    FRONTEL_GL(
        glProgramUniform1f(p->id(), p->Uniform("max_range_m"), static_cast<float>(camera_.max_range_m)));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("depth_scale"), kDepthScale));
  }
  FRONTEL_GL(
      glProgramUniform2i(reduce_->id(), reduce_->Uniform("image_size"), camera_.width, camera_.height));
  FRONTEL_GL(glProgramUniform1f(reduce_->id(), reduce_->Uniform("pixel_scale"),
                                static_cast<float>(1.0 / (camera_.fx * camera_.fy))));
  FRONTEL_GL(glProgramUniform1i(sum_->id(), sum_->Uniform("tiles_per_view"), tiles_x_ * tiles_y_));
}

void GlSplatter::EnsureTargets(int w, int h) {
  w = std::max(w, camera_.width);
  h = std::max(h, camera_.height);
  if (layers_ != 0 && w == target_w_ && h == target_h_) return;
  ReleaseTargets();
  const int layers = params_.views_per_batch;
  FRONTEL_GL(glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &layers_));
  FRONTEL_GL(glTextureStorage3D(layers_, 1, GL_RG32F, w, h, layers));
  FRONTEL_GL(glTextureParameteri(layers_, GL_TEXTURE_MIN_FILTER, GL_NEAREST));
  FRONTEL_GL(glTextureParameteri(layers_, GL_TEXTURE_MAG_FILTER, GL_NEAREST));
  FRONTEL_GL(glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &depth_));
  FRONTEL_GL(glTextureStorage3D(depth_, 1, GL_DEPTH_COMPONENT32F, w, h, layers));
  FRONTEL_GL(glCreateFramebuffers(1, &framebuffer_));
  // Whole arrays attached: the framebuffer is layered, gl_Layer picks the image.
  FRONTEL_GL(glNamedFramebufferTexture(framebuffer_, GL_COLOR_ATTACHMENT0, layers_, 0));
  FRONTEL_GL(glNamedFramebufferTexture(framebuffer_, GL_DEPTH_ATTACHMENT, depth_, 0));
  const GLenum status = glCheckNamedFramebufferStatus(framebuffer_, GL_FRAMEBUFFER);
  gl::CheckGl("glCheckNamedFramebufferStatus", __FILE__, __LINE__);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("GL: scorer framebuffer incomplete (status " + std::to_string(status) + ")");
  }
  target_w_ = w;
  target_h_ = h;

  // A point whose centre is outside the clip volume is dropped whole, so the
  // viewport reaches guard_px_ beyond the target on every side: a sprite of
  // at most max_point_px_ centred outside the guard band cannot touch it.
  GLfloat point_range[2] = {1, 1};
  GLint max_viewport[2] = {0, 0};
  GLfloat bounds[2] = {0, 0};
  FRONTEL_GL(glGetFloatv(GL_POINT_SIZE_RANGE, point_range));
  FRONTEL_GL(glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport));
  FRONTEL_GL(glGetFloatv(GL_VIEWPORT_BOUNDS_RANGE, bounds));
  const int room = std::min({(max_viewport[0] - w) / 2, (max_viewport[1] - h) / 2, static_cast<int>(-bounds[0])});
  guard_px_ = std::max(0, std::min(room, static_cast<int>(std::ceil(point_range[1] / 2)) + 2));
  max_point_px_ = std::min(point_range[1], 2.0f * static_cast<float>(guard_px_ - 2));
  if (params_.max_point_px > 0)
    max_point_px_ = std::min(max_point_px_, static_cast<float>(params_.max_point_px));
  if (max_point_px_ < 1) max_point_px_ = 0;  // every disk takes the quad pass
  const float vw = static_cast<float>(w + 2 * guard_px_);
  const float vh = static_cast<float>(h + 2 * guard_px_);
  const float g = static_cast<float>(guard_px_);
  for (const gl::GlProgram* p : {points_.get(), quads_.get()}) {
    FRONTEL_GL(glProgramUniform4f(p->id(), p->Uniform("pixel_to_ndc"), 2 / vw, 2 / vh,
                                  2 * (0.5f + g) / vw - 1, 2 * (0.5f + g) / vh - 1));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("max_point_px"), max_point_px_));
  }
}

bool GlSplatter::Upload(const std::vector<DiskBlock>& blocks, int64_t map_version) {
  if (uploaded_ && map_version >= 0 && map_version == uploaded_version_) return false;
  context_->MakeCurrent();
  std::vector<GpuDisk> disks;
  size_t total = 0;
  for (const DiskBlock& b : blocks) total += b.disks.size();
  if (total > static_cast<size_t>(INT32_MAX)) throw std::invalid_argument("GlSplatter: more than 2^31 disks");
  disks.reserve(total);
  blocks_.clear();
  blocks_.reserve(blocks.size());
  for (const DiskBlock& b : blocks) {
    BlockRange range;
    range.center_W = b.center_W;
    range.radius_m = b.radius_m;
    range.first = static_cast<int32_t>(disks.size());
    range.count = static_cast<int32_t>(b.disks.size());
    for (const Disk& d : b.disks) {
      disks.push_back({{d.p_W.x(), d.p_W.y(), d.p_W.z()},
                       d.radius_m,
                       {d.n_W.x(), d.n_W.y(), d.n_W.z()},
                       d.frontel ? 1.0f : 0.0f});
      range.max_disk_radius_m = std::max(range.max_disk_radius_m, d.radius_m);
    }
    if (range.count > 0) blocks_.push_back(range);
  }
  max_disk_radius_m_ = 0;
  for (const BlockRange& b : blocks_) max_disk_radius_m_ = std::max<double>(max_disk_radius_m_, b.max_disk_radius_m);
  // Mutable storage: the vertex arrays keep pointing at the buffer across re-uploads.
  FRONTEL_GL(glNamedBufferData(disk_buffer_,
                               static_cast<GLsizeiptr>(std::max<size_t>(1, disks.size()) * sizeof(GpuDisk)),
                               disks.empty() ? nullptr : disks.data(), GL_STATIC_DRAW));
  uploaded_ = true;
  uploaded_version_ = map_version;
  return true;
}

int64_t GlSplatter::PlanDraws(const View& view, const PinholeCamera& frustum, int32_t render, bool cull,
                              DrawLists* lists) {
  // Visible blocks nearest first (so a GPU's early depth test rejects what
  // they hide: the fragment shader declares depth_greater), ranges adjacent
  // in the buffer merged into one draw; blocks that may hold a sprite too
  // big for a point also go to the quad pass.
  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  const double focal = std::max(frustum.fx, frustum.fy);
  draw_order_.clear();
  int64_t culled = 0;
  const BlockCuller culler(frustum, view, max_disk_radius_m_);
  for (const BlockRange& b : blocks_) {
    Eigen::Vector3d c_C;
    if (!cull) {
      c_C = X_CW * b.center_W.cast<double>();
    } else if (!culler.MayMatter(b.center_W, b.radius_m, &c_C)) {
      ++culled;
      continue;
    }
    // Every disk's nearest point is at depth >= c_C.z - radius (the sphere holds it whole).
    draw_order_.push_back({c_C.z() - b.radius_m, &b});
  }
  std::sort(draw_order_.begin(), draw_order_.end(),
            [](const DrawItem& a, const DrawItem& b) { return a.near_z < b.near_z; });
  const size_t first_point = lists->points.size();
  for (const DrawItem& item : draw_order_) {
    const BlockRange& b = *item.block;
    const auto first = static_cast<uint32_t>(b.first), count = static_cast<uint32_t>(b.count);
    if (lists->points.size() > first_point && lists->points.back().first + lists->points.back().count == first) {
      lists->points.back().count += count;
    } else {
      lists->points.push_back({count, 1, first, 0});
      lists->point_render.push_back(render);
    }
    const double z_near = std::max(kNearClipM, item.near_z);
    const double largest = 2 * sprite_scale_ * focal * b.max_disk_radius_m / z_near + 2 + 1e-3;
    if (largest > max_point_px_) {
      // One quad per disk: the disks are the instances (divisor 1 from base_instance).
      lists->quads.push_back({4, count, 0, first});
      lists->quad_render.push_back(render);
    }
  }
  return culled;
}

void GlSplatter::GrowBuffer(unsigned buffer, size_t* capacity, size_t bytes, unsigned usage) {
  if (*capacity >= bytes) return;
  FRONTEL_GL(glNamedBufferData(buffer, static_cast<GLsizeiptr>(bytes), nullptr, usage));
  *capacity = bytes;
}

template <class T>
void GlSplatter::UploadStorage(unsigned buffer, size_t* capacity, const std::vector<T>& data, unsigned binding) {
  GrowBuffer(buffer, capacity, std::max<size_t>(1, data.size()) * sizeof(T), GL_DYNAMIC_DRAW);
  if (!data.empty()) {
    FRONTEL_GL(glNamedBufferSubData(buffer, 0, static_cast<GLsizeiptr>(data.size() * sizeof(T)), data.data()));
  }
  if (binding != kNoBinding) FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, binding, buffer));
}

namespace {

// Fixed state of every disk draw.
void SetDrawState() {
  FRONTEL_GL(glEnable(GL_DEPTH_TEST));
  FRONTEL_GL(glDepthFunc(GL_LESS));  // ties: the disk drawn first wins (CpuSplatter: the lesser tag)
  FRONTEL_GL(glDepthMask(GL_TRUE));
  FRONTEL_GL(glDisable(GL_CULL_FACE));
  FRONTEL_GL(glDisable(GL_BLEND));
  FRONTEL_GL(glDisable(GL_MULTISAMPLE));
  FRONTEL_GL(glEnable(GL_PROGRAM_POINT_SIZE));
}

// One image as the vertex stage reads it (scorer_disk.glsl's Render).
struct GpuRender {
  float R_CW[3][4];
  float p_CW[4];
  float volume[4];
  float intrinsics[4];
  float image[4];
};
static_assert(sizeof(GpuRender) == 112);

GpuRender MakeGpuRender(const View& view, const PinholeCamera& frustum, int layer) {
  GpuRender r{};
  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  const Eigen::Matrix3f R_CW = X_CW.linear().cast<float>();
  const Eigen::Vector3f p_CW = X_CW.translation().cast<float>();
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 3; ++k) r.R_CW[c][k] = R_CW(k, c);
  }
  for (int k = 0; k < 3; ++k) {
    r.p_CW[k] = p_CW[k];
    r.volume[k] = static_cast<float>(view.volume_center_W[k]);
  }
  r.volume[3] = static_cast<float>(view.volume_size_m / 2);
  r.intrinsics[0] = static_cast<float>(frustum.fx);
  r.intrinsics[1] = static_cast<float>(frustum.fy);
  r.intrinsics[2] = static_cast<float>(frustum.cx);
  r.intrinsics[3] = static_cast<float>(frustum.cy);
  r.image[0] = static_cast<float>(frustum.width);
  r.image[1] = static_cast<float>(frustum.height);
  r.image[2] = static_cast<float>(layer);
  return r;
}

}  // namespace

size_t GlSplatter::UploadDraws(const DrawLists& lists) {
  // One indirect buffer, the point commands then the quad commands; entry k
  // of DrawRenders is command k's image.
  std::vector<int32_t> draw_render = lists.point_render;
  draw_render.insert(draw_render.end(), lists.quad_render.begin(), lists.quad_render.end());
  std::vector<DrawCommand> commands = lists.points;
  commands.insert(commands.end(), lists.quads.begin(), lists.quads.end());
  UploadStorage(draw_renders_, &draw_renders_capacity_, draw_render, 3);
  UploadStorage(indirect_, &indirect_capacity_, commands, kNoBinding);
  FRONTEL_GL(glBindBuffer(GL_DRAW_INDIRECT_BUFFER, indirect_));
  SetDrawState();
  FRONTEL_GL(glBindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer_));
  FRONTEL_GL(glViewport(-guard_px_, -guard_px_, target_w_ + 2 * guard_px_, target_h_ + 2 * guard_px_));
  return lists.points.size();
}

void GlSplatter::ClearTargets() {
  const float nothing[2] = {0.0f, 0.0f}, far_depth = 1.0f;
  FRONTEL_GL(glClearNamedFramebufferfv(framebuffer_, GL_COLOR, 0, nothing));
  FRONTEL_GL(glClearNamedFramebufferfv(framebuffer_, GL_DEPTH, 0, &far_depth));
}

ViewImage GlSplatter::Render(const std::vector<DiskBlock>& blocks, const View& view, bool cull,
                             int64_t map_version) {
  Upload(blocks, map_version);
  context_->MakeCurrent();
  EnsureTargets(camera_.width, camera_.height);
  DrawLists lists;
  PlanDraws(view, camera_, 0, cull, &lists);
  UploadStorage(renders_, &renders_capacity_, std::vector<GpuRender>{MakeGpuRender(view, camera_, 0)}, 2);
  const size_t quad_base = UploadDraws(lists);
  ClearTargets();
  DrawBatch(0, lists.points.size(), quad_base, lists.quads.size(), nullptr);
  FRONTEL_GL(glBindVertexArray(0));
  const size_t n = static_cast<size_t>(camera_.width) * camera_.height;
  std::vector<float> o_r(2 * n);
  FRONTEL_GL(glPixelStorei(GL_PACK_ALIGNMENT, 4));
  // Row v of the layer is image row v (the projection does not flip).
  FRONTEL_GL(glGetTextureSubImage(layers_, 0, 0, 0, 0, camera_.width, camera_.height, 1, GL_RG, GL_FLOAT,
                                  static_cast<GLsizei>(o_r.size() * sizeof(float)), o_r.data()));
  ViewImage image;
  image.width = camera_.width;
  image.height = camera_.height;
  image.o.resize(n);
  image.frontel_r.resize(n);
  for (size_t k = 0; k < n; ++k) {
    image.o[k] = o_r[2 * k];
    image.frontel_r[k] = o_r[2 * k + 1];
  }
  return image;
}

void GlSplatter::DrawBatch(size_t first_point, size_t points, size_t first_quad, size_t quads,
                           int64_t* draw_calls) {
  // Commands lie in the indirect buffer (bound), points then quads; the
  // draw_render entry of command k is entry k of DrawRenders.
  auto draw = [&](const gl::GlProgram& program, unsigned vertex_array, GLenum mode, size_t first, size_t count) {
    if (count == 0) return;
    program.Use();
    FRONTEL_GL(glUniform1i(program.Uniform("first_draw"), static_cast<GLint>(first)));
    FRONTEL_GL(glBindVertexArray(vertex_array));
    FRONTEL_GL(glMultiDrawArraysIndirect(mode, reinterpret_cast<const void*>(first * sizeof(DrawCommand)),
                                         static_cast<GLsizei>(count), 0));
    if (draw_calls) ++*draw_calls;
  };
  draw(*points_, point_array_, GL_POINTS, first_point, points);
  draw(*quads_, quad_array_, GL_TRIANGLE_STRIP, first_quad, quads);
}

ViewImage GlSplatter::Render(const std::vector<Disk>& disks, const View& view) {
  std::vector<DiskBlock> one(1);
  one[0].disks = disks;
  ComputeBounds(&one[0]);
  return Render(one, view, false);
}

double GlSplatter::Gain(const ViewImage& image) const {
  const double pixel_scale = 1.0 / (camera_.fx * camera_.fy);
  double gain = 0;
  for (size_t k = 0; k < image.o.size(); ++k) {
    if (image.o[k] < 0) gain += PixelGain(-image.o[k], image.frontel_r[k], pixel_scale);
  }
  return gain;
}

std::vector<float> GlSplatter::Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                                     bool cull, Stats* stats, int64_t map_version) {
  return Score(blocks, views, ScoreOptions{cull, false}, stats, map_version);
}

std::vector<float> GlSplatter::Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                                     const ScoreOptions& options, Stats* stats, int64_t map_version) {
  Stats s;
  const auto t0 = std::chrono::steady_clock::now();
  s.uploaded = Upload(blocks, map_version);
  const auto t1 = std::chrono::steady_clock::now();
  s.upload_s = s.uploaded ? Seconds(t0, t1) : 0.0;
  std::vector<float> gains(views.size(), 0.0f);
  if (views.empty()) {
    if (stats) *stats = s;
    return gains;
  }
  context_->MakeCurrent();

  // The images, in batches of views_per_batch layers; each view one output
  // (its layer, or its roll's lookup into its group's layer).
  const std::vector<RenderItem> items = PlanRenders(camera_, views, options.roll_sharing);
  // Each distinct roll image's lookups, concatenated in order of first use:
  // where its first entry lies, uploaded unless the same as the last request's.
  const size_t roll_pixels = static_cast<size_t>(camera_.width) * camera_.height;
  int need_w = camera_.width, need_h = camera_.height;
  std::map<const RollImage*, size_t> lookup_first;
  std::vector<const RollImage*> roll_images;
  std::vector<std::vector<int64_t>> roll_keys;
  size_t lookup_entries = 0;
  for (const RenderItem& item : items) {
    if (!item.rolls) continue;
    need_w = std::max(need_w, item.rolls->width);
    need_h = std::max(need_h, item.rolls->height);
    if (lookup_first.emplace(item.rolls.get(), lookup_entries).second) {
      roll_images.push_back(item.rolls.get());
      roll_keys.push_back(item.rolls->roll_key);
      lookup_entries += item.rolls->lookup.size() * roll_pixels;
    }
  }
  EnsureTargets(need_w, need_h);
  if (lookup_entries > static_cast<size_t>(INT32_MAX)) throw std::invalid_argument("GlSplatter: too many rolls");
  if (roll_keys != uploaded_roll_keys_) {
    std::vector<int32_t> lookups;
    lookups.reserve(lookup_entries);
    for (const RollImage* image : roll_images) {
      for (const auto& table : image->lookup) lookups.insert(lookups.end(), table.begin(), table.end());
    }
    UploadStorage(lookups_, &lookups_capacity_, lookups, kNoBinding);
    uploaded_roll_keys_ = roll_keys;
  }

  const size_t batch = static_cast<size_t>(params_.views_per_batch);
  const size_t batches = (items.size() + batch - 1) / batch;
  std::vector<GpuRender> renders;
  renders.reserve(items.size());
  std::vector<std::array<int32_t, 4>> outputs;
  outputs.reserve(views.size());
  DrawLists lists;
  // Per batch: its commands' ranges and its outputs' range.
  struct BatchRange {
    size_t first_point, points, first_quad, quads, first_output, outputs;
  };
  std::vector<BatchRange> ranges(batches);
  for (size_t b = 0; b < batches; ++b) {
    BatchRange& range = ranges[b];
    range.first_point = lists.points.size();
    range.first_quad = lists.quads.size();
    range.first_output = outputs.size();
    for (size_t i = b * batch; i < std::min(items.size(), (b + 1) * batch); ++i) {
      const RenderItem& item = items[i];
      const int layer = static_cast<int>(i - b * batch);
      const View& view = views[item.views.front()];
      const PinholeCamera& frustum = item.rolls ? item.rolls->frustum : camera_;
      renders.push_back(MakeGpuRender(view, frustum, layer));
      s.blocks_culled += PlanDraws(view, frustum, static_cast<int32_t>(i), options.cull, &lists);
      ++s.renders;
      if (item.rolls) ++s.roll_groups;
      const size_t first_entry = item.rolls ? lookup_first.at(item.rolls.get()) : 0;
      for (size_t r = 0; r < item.views.size(); ++r) {
        const int32_t lookup = item.rolls ? static_cast<int32_t>(first_entry + r * roll_pixels) : -1;
        const int32_t width = item.rolls ? item.rolls->width : camera_.width;
        outputs.push_back({layer, lookup, width, static_cast<int32_t>(item.views[r])});
      }
    }
    range.points = lists.points.size() - range.first_point;
    range.quads = lists.quads.size() - range.first_quad;
    range.outputs = outputs.size() - range.first_output;
  }
  s.quad_blocks = static_cast<int64_t>(lists.quads.size());  // one command per block
  // Everything a request draws and reduces is uploaded once.
  UploadStorage(renders_, &renders_capacity_, renders, 2);
  UploadStorage(outputs_, &outputs_capacity_, outputs, 4);
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, lookups_));
  const size_t tiles = static_cast<size_t>(tiles_x_) * tiles_y_;
  GrowBuffer(partials_, &partials_capacity_, outputs.size() * tiles * sizeof(float), GL_DYNAMIC_COPY);
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_));
  GrowBuffer(gains_, &gains_capacity_, views.size() * sizeof(float), GL_DYNAMIC_READ);
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, gains_));
  FRONTEL_GL(glBindTextureUnit(0, layers_));
  const size_t quad_base = UploadDraws(lists);
  const int first_output_location = reduce_->Uniform("first_output");
  // GPU time of each batch's drawing and reduction, read when everything is done.
  std::vector<GLuint> queries(2 * batches);
  FRONTEL_GL(glCreateQueries(GL_TIME_ELAPSED, static_cast<GLsizei>(queries.size()), queries.data()));
  try {
    for (size_t b = 0; b < batches; ++b) {
      const BatchRange& range = ranges[b];
      FRONTEL_GL(glBeginQuery(GL_TIME_ELAPSED, queries[2 * b]));
      ClearTargets();
      DrawBatch(range.first_point, range.points, quad_base + range.first_quad, range.quads, &s.draw_calls);
      FRONTEL_GL(glEndQuery(GL_TIME_ELAPSED));
      FRONTEL_GL(glBeginQuery(GL_TIME_ELAPSED, queries[2 * b + 1]));
      reduce_->Use();
      FRONTEL_GL(glUniform1i(first_output_location, static_cast<GLint>(range.first_output)));
      FRONTEL_GL(glDispatchCompute(static_cast<GLuint>(tiles_x_), static_cast<GLuint>(tiles_y_),
                                   static_cast<GLuint>(range.outputs)));
      FRONTEL_GL(glEndQuery(GL_TIME_ELAPSED));
    }
    // Every output's partial sums are in place; one view per work group.
    FRONTEL_GL(glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT));
    sum_->Use();
    FRONTEL_GL(glDispatchCompute(static_cast<GLuint>(outputs.size()), 1, 1));
    FRONTEL_GL(glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT));
    FRONTEL_GL(glBindVertexArray(0));
    FRONTEL_GL(glFinish());
    const auto t2 = std::chrono::steady_clock::now();
    FRONTEL_GL(glGetNamedBufferSubData(gains_, 0, static_cast<GLsizeiptr>(views.size() * sizeof(float)),
                                       gains.data()));
    const auto t3 = std::chrono::steady_clock::now();
    s.download_s = Seconds(t2, t3);
    for (size_t b = 0; b < batches; ++b) {
      GLuint64 render_ns = 0, reduce_ns = 0;
      FRONTEL_GL(glGetQueryObjectui64v(queries[2 * b], GL_QUERY_RESULT, &render_ns));
      FRONTEL_GL(glGetQueryObjectui64v(queries[2 * b + 1], GL_QUERY_RESULT, &reduce_ns));
      s.render_s += static_cast<double>(render_ns) * 1e-9;
      s.reduce_s += static_cast<double>(reduce_ns) * 1e-9;
    }
  } catch (...) {
    glDeleteQueries(static_cast<GLsizei>(queries.size()), queries.data());
    throw;
  }
  glDeleteQueries(static_cast<GLsizei>(queries.size()), queries.data());
  s.blocks_drawn = static_cast<int64_t>(blocks_.size()) * s.renders - s.blocks_culled;
  s.total_s = Seconds(t0, std::chrono::steady_clock::now());
  if (stats) *stats = s;
  return gains;
}

std::string GlSplatter::device_description() const { return context_->description(); }
std::string GlSplatter::renderer() const { return context_->renderer(); }
bool GlSplatter::hardware() const { return context_->hardware(); }

namespace {

bool SameCamera(const PinholeCamera& a, const PinholeCamera& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx &&
         a.cy == b.cy && a.min_range_m == b.min_range_m && a.max_range_m == b.max_range_m;
}

class GlBackend final : public ScoreBackend {
 public:
  GlBackend(std::shared_ptr<GlSplatter> splatter, const GlSplatter::ScoreOptions& options)
      : splatter_(std::move(splatter)), options_(options) {}

  const char* name() const override { return "gl"; }
  std::string description() const override { return splatter_->device_description(); }

  std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                           const PinholeCamera& camera, int64_t map_version, BackendRun* run) override {
    if (!SameCamera(splatter_->camera(), camera)) splatter_->SetCamera(camera);
    GlSplatter::Stats stats;
    std::vector<float> gains = splatter_->Score(blocks, views, options_, &stats, map_version);
    if (run != nullptr) {
      run->phase_s = {{"upload", stats.upload_s},
                      {"render", stats.render_s},
                      {"reduce", stats.reduce_s},
                      {"download", stats.download_s}};
      run->blocks_culled = stats.blocks_culled;
      run->blocks_drawn = stats.blocks_drawn;
    }
    return gains;
  }

 private:
  std::shared_ptr<GlSplatter> splatter_;
  GlSplatter::ScoreOptions options_;
};

}  // namespace

std::unique_ptr<ScoreBackend> MakeGlBackend(std::shared_ptr<GlSplatter> splatter,
                                            const GlSplatter::ScoreOptions& options) {
  if (!splatter) throw std::invalid_argument("MakeGlBackend: no GlSplatter");
  return std::make_unique<GlBackend>(std::move(splatter), options);
}

}  // namespace frontel::scorer
