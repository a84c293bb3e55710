#include "frontel/scorer/gl_splatter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "frontel/common/gain.h"
#include "frontel/gl/gl_context.h"
#include "frontel/gl/gl_headers.h"
#include "frontel/scorer/block_cull.h"

namespace frontel::scorer {
namespace {

// The same near clip as CpuSplatter; both cull with BlockCuller.
constexpr double kNearClipM = 1e-3;
// gl_FragDepth = z * kDepthScale: linear, exact in float (a power of two);
// hits beyond 1/kDepthScale m are beyond any sensor's range and only occlude each other.
constexpr float kDepthScale = 1.0f / 1024.0f;
// scorer_reduce.comp: one work group per kReduceTilePx x kReduceTilePx pixels.
constexpr int kReduceTilePx = 64;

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
  FRONTEL_GL(glCreateBuffers(1, &partials_));
  FRONTEL_GL(glCreateBuffers(1, &gains_));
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
  glDeleteBuffers(1, &partials_);
  glDeleteBuffers(1, &gains_);
  points_.reset();
  quads_.reset();
  reduce_.reset();
  sum_.reset();
}

void GlSplatter::ReleaseTargets() {
  if (!framebuffers_.empty())
    glDeleteFramebuffers(static_cast<GLsizei>(framebuffers_.size()), framebuffers_.data());
  framebuffers_.clear();
  if (layers_ != 0) glDeleteTextures(1, &layers_);
  if (depth_ != 0) glDeleteRenderbuffers(1, &depth_);
  layers_ = depth_ = 0;
}

void GlSplatter::ReleaseMap() {
  blocks_.clear();
  uploaded_ = false;
  uploaded_version_ = -1;
}

void GlSplatter::SetCamera(const PinholeCamera& camera) {
  camera.Validate();
  context_->MakeCurrent();
  const bool resize = !layers_ || camera.width != camera_.width || camera.height != camera_.height;
  camera_ = camera;
  // As CpuSplatter: the image corner is the worst case of eq. 10.
  sprite_scale_ = 1.0 / std::cos(camera_.HalfFovDiagonal());
  if (resize) AllocateTargets();

  // A point whose centre is outside the clip volume is dropped whole, so the
  // viewport reaches guard_px_ beyond the image on every side: a sprite of at
  // most max_point_px_ centred outside the guard band cannot touch the image.
  GLfloat point_range[2] = {1, 1};
  GLint max_viewport[2] = {0, 0};
  GLfloat bounds[2] = {0, 0};
  FRONTEL_GL(glGetFloatv(GL_POINT_SIZE_RANGE, point_range));
  FRONTEL_GL(glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport));
  FRONTEL_GL(glGetFloatv(GL_VIEWPORT_BOUNDS_RANGE, bounds));
  const int room = std::min({(max_viewport[0] - camera_.width) / 2, (max_viewport[1] - camera_.height) / 2,
                             static_cast<int>(-bounds[0])});
  guard_px_ = std::max(0, std::min(room, static_cast<int>(std::ceil(point_range[1] / 2)) + 2));
  max_point_px_ = std::min(point_range[1], 2.0f * static_cast<float>(guard_px_ - 2));
  if (params_.max_point_px > 0)
    max_point_px_ = std::min(max_point_px_, static_cast<float>(params_.max_point_px));
  if (max_point_px_ < 1) max_point_px_ = 0;  // every disk takes the quad pass

  const float vw = static_cast<float>(camera_.width + 2 * guard_px_);
  const float vh = static_cast<float>(camera_.height + 2 * guard_px_);
  const float g = static_cast<float>(guard_px_);
  const float fx = static_cast<float>(camera_.fx), fy = static_cast<float>(camera_.fy);
  for (const gl::GlProgram* p : {points_.get(), quads_.get()}) {
    FRONTEL_GL(glProgramUniform4f(p->id(), p->Uniform("intrinsics"), fx, fy, static_cast<float>(camera_.cx),
                                  static_cast<float>(camera_.cy)));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("sprite_scale"), static_cast<float>(sprite_scale_)));
    FRONTEL_GL(glProgramUniform4f(p->id(), p->Uniform("pixel_to_ndc"), 2 / vw, 2 / vh,
                                  2 * (0.5f + g) / vw - 1, 2 * (0.5f + g) / vh - 1));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("max_point_px"), max_point_px_));
    FRONTEL_GL(
        glProgramUniform1f(p->id(), p->Uniform("min_range_m"), static_cast<float>(camera_.min_range_m)));
    FRONTEL_GL(
        glProgramUniform1f(p->id(), p->Uniform("max_range_m"), static_cast<float>(camera_.max_range_m)));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("depth_scale"), kDepthScale));
  }
  FRONTEL_GL(glProgramUniform2f(quads_->id(), quads_->Uniform("image_size"),
                                static_cast<float>(camera_.width), static_cast<float>(camera_.height)));
  FRONTEL_GL(
      glProgramUniform2i(reduce_->id(), reduce_->Uniform("image_size"), camera_.width, camera_.height));
  FRONTEL_GL(glProgramUniform1f(reduce_->id(), reduce_->Uniform("pixel_scale"),
                                static_cast<float>(1.0 / (camera_.fx * camera_.fy))));
  FRONTEL_GL(glProgramUniform1i(sum_->id(), sum_->Uniform("tiles_per_view"), tiles_x_ * tiles_y_));
}

void GlSplatter::AllocateTargets() {
  ReleaseTargets();
  const int w = camera_.width, h = camera_.height, layers = params_.views_per_batch;
  FRONTEL_GL(glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &layers_));
  FRONTEL_GL(glTextureStorage3D(layers_, 1, GL_RG32F, w, h, layers));
  FRONTEL_GL(glTextureParameteri(layers_, GL_TEXTURE_MIN_FILTER, GL_NEAREST));
  FRONTEL_GL(glTextureParameteri(layers_, GL_TEXTURE_MAG_FILTER, GL_NEAREST));
  FRONTEL_GL(glCreateRenderbuffers(1, &depth_));
  FRONTEL_GL(glNamedRenderbufferStorage(depth_, GL_DEPTH_COMPONENT32F, w, h));
  framebuffers_.assign(static_cast<size_t>(layers), 0);
  FRONTEL_GL(glCreateFramebuffers(layers, framebuffers_.data()));
  for (int k = 0; k < layers; ++k) {
    const unsigned fb = framebuffers_[static_cast<size_t>(k)];
    FRONTEL_GL(glNamedFramebufferTextureLayer(fb, GL_COLOR_ATTACHMENT0, layers_, 0, k));
    FRONTEL_GL(glNamedFramebufferRenderbuffer(fb, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_));
    const GLenum status = glCheckNamedFramebufferStatus(fb, GL_FRAMEBUFFER);
    gl::CheckGl("glCheckNamedFramebufferStatus", __FILE__, __LINE__);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error("GL: scorer framebuffer incomplete (status " + std::to_string(status) + ")");
    }
  }
  tiles_x_ = (w + kReduceTilePx - 1) / kReduceTilePx;
  tiles_y_ = (h + kReduceTilePx - 1) / kReduceTilePx;
  FRONTEL_GL(glNamedBufferData(partials_,
                               static_cast<GLsizeiptr>(sizeof(float)) * tiles_x_ * tiles_y_ * layers, nullptr,
                               GL_DYNAMIC_COPY));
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

int64_t GlSplatter::DrawView(const View& view, int layer, bool cull, int64_t* quad_blocks) {
  const unsigned fb = framebuffers_[static_cast<size_t>(layer)];
  FRONTEL_GL(glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fb));
  FRONTEL_GL(
      glViewport(-guard_px_, -guard_px_, camera_.width + 2 * guard_px_, camera_.height + 2 * guard_px_));
  const float nothing[2] = {0.0f, 0.0f}, far_depth = 1.0f;
  FRONTEL_GL(glClearNamedFramebufferfv(fb, GL_COLOR, 0, nothing));
  FRONTEL_GL(glClearNamedFramebufferfv(fb, GL_DEPTH, 0, &far_depth));

  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  const Eigen::Matrix3f R_CW = X_CW.linear().cast<float>();
  const Eigen::Vector3f p_CW = X_CW.translation().cast<float>();
  const Eigen::Vector3f center_W = view.volume_center_W.cast<float>();
  const float half_volume = static_cast<float>(view.volume_size_m / 2);
  for (const gl::GlProgram* p : {points_.get(), quads_.get()}) {
    FRONTEL_GL(glProgramUniformMatrix3fv(p->id(), p->Uniform("R_CW"), 1, GL_FALSE, R_CW.data()));
    FRONTEL_GL(glProgramUniform3fv(p->id(), p->Uniform("p_CW"), 1, p_CW.data()));
    FRONTEL_GL(glProgramUniform3fv(p->id(), p->Uniform("volume_center_W"), 1, center_W.data()));
    FRONTEL_GL(glProgramUniform1f(p->id(), p->Uniform("half_volume_m"), half_volume));
  }

  // Visible blocks nearest first (so a GPU's early depth test rejects what
  // they hide: the fragment shader declares depth_greater), ranges adjacent
  // in the buffer merged into one; blocks that may hold a sprite too big for
  // a point also go to the quad pass.
  const double focal = std::max(camera_.fx, camera_.fy);
  draw_first_.clear();
  draw_count_.clear();
  draw_order_.clear();
  std::vector<const BlockRange*> quad_ranges;
  int64_t culled = 0;
  const BlockCuller culler(camera_, view, max_disk_radius_m_);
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
  for (const DrawItem& item : draw_order_) {
    const BlockRange& b = *item.block;
    if (!draw_count_.empty() && draw_first_.back() + draw_count_.back() == b.first) {
      draw_count_.back() += b.count;
    } else {
      draw_first_.push_back(b.first);
      draw_count_.push_back(b.count);
    }
    const double z_near = std::max(kNearClipM, item.near_z);
    const double largest = 2 * sprite_scale_ * focal * b.max_disk_radius_m / z_near + 2 + 1e-3;
    if (largest > max_point_px_) quad_ranges.push_back(&b);
  }
  if (!draw_first_.empty()) {
    points_->Use();
    FRONTEL_GL(glBindVertexArray(point_array_));
    FRONTEL_GL(glMultiDrawArrays(GL_POINTS, draw_first_.data(), draw_count_.data(),
                                 static_cast<GLsizei>(draw_first_.size())));
  }
  if (!quad_ranges.empty()) {
    quads_->Use();
    FRONTEL_GL(glBindVertexArray(quad_array_));
    for (const BlockRange* b : quad_ranges) {
      FRONTEL_GL(glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 4, b->count,
                                                   static_cast<GLuint>(b->first)));
    }
  }
  if (quad_blocks) *quad_blocks += static_cast<int64_t>(quad_ranges.size());
  return culled;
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

}  // namespace

ViewImage GlSplatter::Render(const std::vector<DiskBlock>& blocks, const View& view, bool cull,
                             int64_t map_version) {
  Upload(blocks, map_version);
  context_->MakeCurrent();
  SetDrawState();
  DrawView(view, 0, cull, nullptr);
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
  if (gains_capacity_ < views.size()) {
    FRONTEL_GL(glNamedBufferData(gains_, static_cast<GLsizeiptr>(views.size() * sizeof(float)), nullptr,
                                 GL_DYNAMIC_READ));
    gains_capacity_ = views.size();
  }
  SetDrawState();
  FRONTEL_GL(glBindTextureUnit(0, layers_));
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_));
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, gains_));
  const int first_view_location = sum_->Uniform("first_view");
  const size_t batch = static_cast<size_t>(params_.views_per_batch);
  const size_t batches = (views.size() + batch - 1) / batch;
  // GPU time of each batch's drawing and reduction, read when everything is done.
  std::vector<GLuint> queries(2 * batches);
  FRONTEL_GL(glCreateQueries(GL_TIME_ELAPSED, static_cast<GLsizei>(queries.size()), queries.data()));
  try {
    for (size_t b = 0; b < batches; ++b) {
      const size_t first = b * batch, count = std::min(batch, views.size() - first);
      FRONTEL_GL(glBeginQuery(GL_TIME_ELAPSED, queries[2 * b]));
      for (size_t k = 0; k < count; ++k) {
        s.blocks_culled += DrawView(views[first + k], static_cast<int>(k), cull, &s.quad_blocks);
      }
      FRONTEL_GL(glEndQuery(GL_TIME_ELAPSED));
      FRONTEL_GL(glBeginQuery(GL_TIME_ELAPSED, queries[2 * b + 1]));
      reduce_->Use();
      FRONTEL_GL(glDispatchCompute(static_cast<GLuint>(tiles_x_), static_cast<GLuint>(tiles_y_),
                                   static_cast<GLuint>(count)));
      FRONTEL_GL(glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT));
      sum_->Use();
      FRONTEL_GL(glUniform1i(first_view_location, static_cast<GLint>(first)));
      FRONTEL_GL(glDispatchCompute(static_cast<GLuint>(count), 1, 1));
      // The next batch's reduction overwrites the partials this one read.
      FRONTEL_GL(glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT));
      FRONTEL_GL(glEndQuery(GL_TIME_ELAPSED));
    }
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
  s.blocks_drawn = static_cast<int64_t>(blocks_.size() * views.size()) - s.blocks_culled;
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
  GlBackend(std::shared_ptr<GlSplatter> splatter, bool cull) : splatter_(std::move(splatter)), cull_(cull) {}

  const char* name() const override { return "gl"; }
  std::string description() const override { return splatter_->device_description(); }

  std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                           const PinholeCamera& camera, int64_t map_version, BackendRun* run) override {
    if (!SameCamera(splatter_->camera(), camera)) splatter_->SetCamera(camera);
    GlSplatter::Stats stats;
    std::vector<float> gains = splatter_->Score(blocks, views, cull_, &stats, map_version);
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
  bool cull_;
};

}  // namespace

std::unique_ptr<ScoreBackend> MakeGlBackend(std::shared_ptr<GlSplatter> splatter, bool cull) {
  if (!splatter) throw std::invalid_argument("MakeGlBackend: no GlSplatter");
  return std::make_unique<GlBackend>(std::move(splatter), cull);
}

}  // namespace frontel::scorer
