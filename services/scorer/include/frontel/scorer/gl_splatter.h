#pragma once
// The `gl` renderer backend of frontel-scorer (paper Sec. III-C/D, DESIGN.md
// §3-4): the semantics of CpuSplatter on OpenGL 4.5 through headless EGL
// (an NVIDIA GPU through EGL_EXT_platform_device when present, Mesa llvmpipe
// otherwise). Each disk is a point sprite of size l = 2 F r / z enlarged by
// 1 / cos(HFOV) (eq. 9-10); sprites above the largest point size the driver
// draws (GL_POINT_SIZE_RANGE, and the guard band) are drawn as instanced
// quads instead. The fragment shader does the exact ray-disk test and writes
// the hit depth, so oblique disks are ellipses and depth-test right.
// The gain (eq. 14-17) is reduced on the GPU: a request of n views reads
// back n floats, never an image (shaders/scorer_*).
//
// Built for GPUs: the images of a batch are layers of one layered target,
// and each batch is two multi-draws (points, then quads) whatever its number
// of views: each draw names its image, whose camera and layer the vertex
// stage reads from a buffer (GL_ARB_shader_draw_parameters and
// GL_ARB_shader_viewport_layer_array, both in Mesa's llvmpipe and NVIDIA's
// driver). With roll sharing (roll_groups.h) the rolls of a viewpoint are
// one image, and each roll's pixels are read through its lookup table in the
// reduction, as the cpu splatter reads them.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/config.h"
#include "frontel/scorer/score_backend.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::gl {
class EglContext;
class GlProgram;
}  // namespace frontel::gl

namespace frontel::scorer {

/// services.frontel-scorer.gl in config/system.yaml.
struct GlSplatterParams {
  std::string shader_dir;      ///< "" = FindShaderDir()
  int views_per_batch = 16;    ///< images rendered into layers of one target before each reduction
  bool allow_software = true;  ///< accept llvmpipe when no hardware device is found
  double max_point_px = 0;     ///< largest sprite drawn as a point (else a quad), px; 0: the driver's limit
  template <class V>
  void Visit(V& v) {
    v("shader_dir", shader_dir,
      "GLSL folder (empty: $FRONTEL_SHADER_DIR, ./shaders, or shaders/ above the program)");
    v("views_per_batch", views_per_batch,
      "images (a view, or with roll sharing a viewpoint's rolls) rendered into one layered target per reduction",
      config::InRange<int>(1, 256));
    v("allow_software", allow_software, "accept a software renderer (llvmpipe) for backend gl");
    v("max_point_px", max_point_px,
      "largest sprite drawn as a point, larger ones as quads, px (0: GL_POINT_SIZE_RANGE)",
      config::InRange<double>(0, 65536));
  }
};

/// One GL pass: owns its EGL context, programs, layered targets and the map's
/// vertex buffer. Use from one thread (the one that built it).
class GlSplatter {
 public:
  /// Throws std::invalid_argument for a bad camera or params, std::runtime_error
  /// for EGL/GL/shader failures (with the driver's log).
  explicit GlSplatter(const PinholeCamera& camera, const GlSplatterParams& params = {});
  ~GlSplatter();
  GlSplatter(const GlSplatter&) = delete;
  GlSplatter& operator=(const GlSplatter&) = delete;

  /// Switches to another camera (reallocates the targets when the size changes;
  /// the uploaded map stays).
  void SetCamera(const PinholeCamera& camera);

  /// Uploads the blocks' disks into one vertex buffer (block after block,
  /// in order) unless map_version >= 0 equals the version uploaded last.
  /// Returns true when it uploaded.
  bool Upload(const std::vector<DiskBlock>& blocks, int64_t map_version = -1);

  /// o_ij of one view (read back; for tests and images). Uploads as Upload(blocks, map_version).
  ViewImage Render(const std::vector<DiskBlock>& blocks, const View& view, bool cull = true,
                   int64_t map_version = -1);
  ViewImage Render(const std::vector<Disk>& disks, const View& view);

  /// The gain of eq. 14 with the weights of eq. 15 summed on the CPU, m^2
  /// (the formula of CpuSplatter::Gain; checks the GPU reduction).
  double Gain(const ViewImage& image) const;

  struct ScoreOptions {
    bool cull = true;           ///< skip blocks outside a view's frustum or range (the same gains)
    bool roll_sharing = false;  ///< one image per group of rolls (roll_groups.h)
  };
  struct Stats {
    int64_t blocks_drawn = 0;
    int64_t blocks_culled = 0;
    int64_t renders = 0;      ///< images rendered (a roll group counts once)
    int64_t roll_groups = 0;  ///< groups of >= 2 views rendered once
    int64_t draw_calls = 0;   ///< multi-draws issued (two per batch at most)
    int64_t quad_blocks = 0;  ///< blocks that also ran the quad pass (some sprite too big for a point)
    bool uploaded = false;    ///< the map was uploaded for this call
    double upload_s = 0;      ///< building and uploading the vertex buffer (wall), s
    double render_s = 0;      ///< GPU time drawing (timer queries), s
    double reduce_s = 0;      ///< GPU time of the gain reduction (timer queries), s
    double download_s = 0;    ///< waiting for the GPU and reading the n gains back (wall), s
    double total_s = 0;       ///< the whole call (wall), s
  };
  /// Gains of many views (m^2): images rendered views_per_batch at a time
  /// into layers, each batch reduced by compute shaders into a gain buffer,
  /// read back once at the end. With cull, blocks outside an image's frustum
  /// or range are skipped (the same gains: see CpuSplatter::Render).
  std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                           const ScoreOptions& options, Stats* stats = nullptr, int64_t map_version = -1);
  /// Per roll (no roll sharing).
  std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                           bool cull = true, Stats* stats = nullptr, int64_t map_version = -1);

  const PinholeCamera& camera() const { return camera_; }
  /// GL renderer, version and EGL platform, for start-up logs.
  std::string device_description() const;
  /// GL_RENDERER.
  std::string renderer() const;
  /// A hardware (non-software) renderer.
  bool hardware() const;
  /// The largest sprite drawn as a point, px; larger ones are drawn as quads.
  float max_point_px() const { return max_point_px_; }

 private:
  struct BlockRange {
    Eigen::Vector3f center_W;
    float radius_m = 0;
    float max_disk_radius_m = 0;
    int32_t first = 0, count = 0;
  };
  /// One indirect draw (GL's DrawArraysIndirectCommand).
  struct DrawCommand {
    uint32_t count, instance_count, first, base_instance;
  };
  /// The draws of a request: per batch its point and quad commands, each
  /// command's image in draw_render (the same index).
  struct DrawLists {
    std::vector<DrawCommand> points, quads;
    std::vector<int32_t> point_render, quad_render;
  };
  /// Checks the extensions the vertex stage needs; throws naming the missing one.
  void CheckCapabilities() const;
  /// Layered targets of at least the camera's size and w x h.
  void EnsureTargets(int w, int h);
  void ReleaseTargets();
  void ReleaseMap();
  /// Appends the draws of one image (render index `render`) seen from `view`
  /// through `frustum`; returns the blocks culled.
  int64_t PlanDraws(const View& view, const PinholeCamera& frustum, int32_t render, bool cull, DrawLists* lists);
  /// Uploads the draws' commands and images into the indirect buffer and
  /// DrawRenders, binds them, the draw state and the targets; returns the
  /// first quad command's index.
  size_t UploadDraws(const DrawLists& lists);
  /// Clears every layer of the targets (nothing, far).
  void ClearTargets();
  /// Issues one batch's two multi-draws from the bound indirect buffer.
  void DrawBatch(size_t first_point, size_t points, size_t first_quad, size_t quads, int64_t* draw_calls);
  /// Makes `buffer` hold at least `bytes` (contents lost when it grows).
  void GrowBuffer(unsigned buffer, size_t* capacity, size_t bytes, unsigned usage);
  /// Uploads `data` into `buffer` (growing it) and binds it to SSBO `binding`.
  template <class T>
  void UploadStorage(unsigned buffer, size_t* capacity, const std::vector<T>& data, unsigned binding);

  PinholeCamera camera_;
  struct DrawItem {
    double near_z;  ///< nearest depth of the block's bounding sphere, m
    const BlockRange* block;
  };
  std::vector<DrawItem> draw_order_;  ///< per image, reused
  double max_disk_radius_m_ = 0;  ///< of the uploaded map (BlockCuller)
  GlSplatterParams params_;
  double sprite_scale_ = 1;
  std::unique_ptr<gl::EglContext> context_;
  std::unique_ptr<gl::GlProgram> points_, quads_, reduce_, sum_;
  float max_point_px_ = 1;
  int guard_px_ = 0;
  // Targets: views_per_batch layers of RG32F (o_ij, frontel radius) and of depth, one layered framebuffer.
  unsigned layers_ = 0, depth_ = 0, framebuffer_ = 0;
  int target_w_ = 0, target_h_ = 0;
  int tiles_x_ = 0, tiles_y_ = 0;
  // Per request: images, draws, outputs (one per view), partial sums, gains, roll lookups.
  unsigned renders_ = 0, draw_renders_ = 0, indirect_ = 0, outputs_ = 0, partials_ = 0, gains_ = 0,
           lookups_ = 0;
  size_t renders_capacity_ = 0, draw_renders_capacity_ = 0, indirect_capacity_ = 0, outputs_capacity_ = 0,
         partials_capacity_ = 0, gains_capacity_ = 0, lookups_capacity_ = 0;
  /// The roll images whose lookups lie in lookups_ (by roll key and size), in order.
  std::vector<std::vector<int64_t>> uploaded_roll_keys_;
  // The map.
  unsigned disk_buffer_ = 0, point_array_ = 0, quad_array_ = 0;
  std::vector<BlockRange> blocks_;
  int64_t uploaded_version_ = -1;
  bool uploaded_ = false;
};

/// A GlSplatter as the scorer's backend (score_backend.h): switches its
/// camera when a request's differs, keeps the map uploaded while the map
/// version is the same. options: as GlSplatter::Score.
std::unique_ptr<ScoreBackend> MakeGlBackend(std::shared_ptr<GlSplatter> splatter,
                                            const GlSplatter::ScoreOptions& options);

}  // namespace frontel::scorer
