#version 450 core
#extension GL_ARB_shader_draw_parameters : require
#extension GL_ARB_shader_viewport_layer_array : require
// frontel-scorer gl backend, pass 1: each disk as a point sprite. Sprites
// larger than max_point_px are left to the quad pass (scorer_quads.vert).

#include "scorer_disk.glsl"

void main() {
  const Sprite s = ProjectDisk();
  if (!s.drawn || s.size_px > max_point_px) {
    gl_Position = kOutsideClip;
    gl_PointSize = 1.0;
    return;
  }
  gl_Position = ClipOfPixel(s.uv, s.depth_floor);
  gl_PointSize = s.size_px;
}
