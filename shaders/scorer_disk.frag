#version 450 core
// frontel-scorer gl backend: the exact ray-disk test of CpuSplatter (so
// oblique disks are ellipses) and o_ij of eq. 7: +z surfel, -z frontel, 0
// when nearer than the minimum range, beyond the maximum or outside the
// view's volume (such disks still occlude: they write depth).

flat in vec3 disk_p_C;
flat in vec3 disk_n_C;
flat in float disk_r_m;
flat in int disk_flags;
flat in vec4 disk_intrinsics;  // fx, fy, cx, cy of the disk's image (px)

uniform float min_range_m;
uniform float max_range_m;
uniform float depth_scale;  // gl_FragDepth = z * depth_scale, in [0, 1]

layout(location = 0) out vec2 o_r;  // o_ij, m; frontel radius, m
// Never nearer than the vertex's depth (Sprite.depth_floor): the GPU may
// test depth before running this shader.
layout(depth_greater) out float gl_FragDepth;

const int FLAG_FRONTEL = 1;
const int FLAG_INSIDE_VOLUME = 2;
const int FLAG_SUBPIXEL = 4;

void main() {
  float t;
  if ((disk_flags & FLAG_SUBPIXEL) != 0) {
    t = disk_p_C.z;
  } else {
    // Window (i + 1/2, j + 1/2) is pixel (i, j): the ray (dx, dy, 1) meets
    // the disk's plane at depth t = (n.p) / (n.d).
    const vec2 pixel = gl_FragCoord.xy - 0.5;
    const vec4 k = disk_intrinsics;
    const vec3 d = vec3((pixel.x - k.z) / k.x, (pixel.y - k.w) / k.y, 1.0);
    const float denom = dot(disk_n_C, d);
    if (abs(denom) < 1e-12) discard;
    t = dot(disk_n_C, disk_p_C) / denom;
    if (!(t > 0.0)) discard;
    const vec3 q = t * d - disk_p_C;
    if (dot(q, q) > disk_r_m * disk_r_m) discard;
  }
  gl_FragDepth = t * depth_scale;
  const bool counted = (disk_flags & FLAG_INSIDE_VOLUME) != 0 && t >= min_range_m && t <= max_range_m;
  const bool frontel = (disk_flags & FLAG_FRONTEL) != 0;
  o_r = vec2(!counted ? 0.0 : frontel ? -t : t, counted && frontel ? disk_r_m : 0.0);
}
