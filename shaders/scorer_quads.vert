#version 450 core
#extension GL_ARB_shader_draw_parameters : require
#extension GL_ARB_shader_viewport_layer_array : require
// frontel-scorer gl backend, pass 2: disks whose sprite exceeds
// max_point_px (near or large disks) as one instanced quad each (a
// 4-vertex triangle strip), clamped to the image; every other disk
// collapses to nothing here.

#include "scorer_disk.glsl"

void main() {
  const Sprite s = ProjectDisk();
  if (!s.drawn || s.size_px <= max_point_px) {
    gl_Position = kOutsideClip;
    return;
  }
  const vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);
  const float half_size = 0.5 * s.size_px;
  const vec2 pixel = clamp(s.uv + (2.0 * corner - 1.0) * half_size, vec2(-2.0), s.image_size + 1.0);
  gl_Position = ClipOfPixel(pixel, s.depth_floor);
}
