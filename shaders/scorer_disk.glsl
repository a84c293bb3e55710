// frontel-scorer gl backend: what both disk passes (point sprites and
// instanced quads) compute per disk, the same as CpuSplatter's SplatDisk.
// Camera frame C: x right, y down, z forward; pixel (u, v) = (fx x/z + cx,
// fy y/z + cy), centre of pixel (0, 0) at (0, 0).
//
// Every image of a batch is drawn by one multi-draw (GlSplatter::Score):
// each draw names its image (draw_render[first_draw + gl_DrawIDARB]), each
// image its camera, its predicted volume and its layer of the targets.
// The including stage enables GL_ARB_shader_draw_parameters and
// GL_ARB_shader_viewport_layer_array (gl_Layer from the vertex stage).

layout(location = 0) in vec3 p_W;     // disk centre, m
layout(location = 1) in float r_m;    // disk radius, m
layout(location = 2) in vec3 n_W;     // unit normal
layout(location = 3) in float kind;   // 1: frontel, 0: surfel

// One image (GlSplatter's GpuRender).
struct Render {
  vec4 R_CW[3];     // world -> camera rotation, columns (xyz)
  vec4 p_CW;        // world origin in C, m (xyz)
  vec4 volume;      // the view's predicted TSDF volume: centre (xyz), half its edge (w), m
  vec4 intrinsics;  // fx, fy, cx, cy (px)
  vec4 image;       // width, height (px), layer, unused
};
layout(std430, binding = 2) readonly buffer Renders { Render renders[]; };
layout(std430, binding = 3) readonly buffer DrawRenders { int draw_render[]; };

uniform int first_draw;           // this multi-draw's first entry of draw_render
uniform float sprite_scale;       // 1 / cos(half FOV), eq. 10
uniform vec4 pixel_to_ndc;        // ndc = pixel * xy + zw (guard-band viewport)
uniform float max_point_px;       // the largest sprite drawn as a point
uniform float depth_scale;        // gl_FragDepth = z * depth_scale (scorer_disk.frag)

flat out vec3 disk_p_C;
flat out vec3 disk_n_C;
flat out float disk_r_m;
flat out int disk_flags;  // FLAG_* below
flat out vec4 disk_intrinsics;

const int FLAG_FRONTEL = 1;
const int FLAG_INSIDE_VOLUME = 2;
const int FLAG_SUBPIXEL = 4;  // smaller than a pixel: takes the pixel of its centre
const float kNearClipM = 1e-3;  // disks this close to the camera plane are not drawn (CpuSplatter too)

struct Sprite {
  bool drawn;         // in front of the camera
  vec2 uv;            // centre pixel
  float size_px;      // side of the square holding every pixel the disk can cover
  float depth_floor;  // window depth no fragment of the disk is nearer than
  vec2 image_size;    // of this draw's image, px
};

// Projects the disk into this draw's image, routes it to the image's layer,
// fills the flat outputs and returns its sprite.
Sprite ProjectDisk() {
  const Render render = renders[draw_render[first_draw + gl_DrawIDARB]];
  const mat3 R_CW = mat3(render.R_CW[0].xyz, render.R_CW[1].xyz, render.R_CW[2].xyz);
  const vec4 intrinsics = render.intrinsics;
  gl_Layer = int(render.image.z);
  Sprite s;
  s.image_size = render.image.xy;
  const vec3 p_C = R_CW * p_W + render.p_CW.xyz;
  s.drawn = p_C.z >= kNearClipM;
  const float fx = intrinsics.x, fy = intrinsics.y;
  const float focal = max(fx, fy);
  s.uv = vec2(fx * p_C.x / p_C.z + intrinsics.z, fy * p_C.y / p_C.z + intrinsics.w);
  // Eq. 9 (l = 2 F r / z) enlarged by 1/cos(HFOV) (eq. 10), sized by the
  // disk's nearest point; +2 px so the square holds every pixel centre
  // CpuSplatter tests (it rounds the bounds outwards).
  const float z_near = max(kNearClipM, p_C.z - r_m);
  const bool subpixel = 2.0 * focal * r_m / p_C.z < 1.0;
  s.size_px = subpixel ? 1.0 : 2.0 * sprite_scale * focal * r_m / z_near + 2.0;
  // Every hit lies at depth >= p_C.z - r_m (unclamped), so the fragment
  // shader's depth is never nearer than this (its layout(depth_greater)
  // promise, which lets a GPU reject hidden fragments before shading them);
  // 0.1% and 2^-22 nearer cover the rounding of the clip-to-window transform.
  s.depth_floor = max(0.0, 0.999 * (p_C.z - r_m) * depth_scale - 2.4e-7);
  const vec3 d_W = p_W - render.volume.xyz;
  const bool inside = max(max(abs(d_W.x), abs(d_W.y)), abs(d_W.z)) <= render.volume.w;
  disk_p_C = p_C;
  disk_n_C = R_CW * n_W;
  disk_r_m = r_m;
  disk_flags = (kind > 0.5 ? FLAG_FRONTEL : 0) | (inside ? FLAG_INSIDE_VOLUME : 0) | (subpixel ? FLAG_SUBPIXEL : 0);
  disk_intrinsics = intrinsics;
  return s;
}

// Clip position of a pixel-centre coordinate at a window depth in [0, 1]
// (the default depth range; the fragment shader writes the true depth).
vec4 ClipOfPixel(vec2 pixel, float window_depth) {
  return vec4(pixel * pixel_to_ndc.xy + pixel_to_ndc.zw, 2.0 * window_depth - 1.0, 1.0);
}

const vec4 kOutsideClip = vec4(2.0, 2.0, 0.0, 1.0);  // culled by the clipper
