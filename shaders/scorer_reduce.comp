#version 450 core
// frontel-scorer gl backend: the gain of eq. 14-17 per tile of each view
// layer, sum over frontel pixels of PixelGain (scorer_gain.glsl).
// One work group per kTile x kTile tile and layer writes one partial sum.

layout(local_size_x = 16, local_size_y = 16) in;
const int kPixelsPerThread = 4;  // per axis: a group covers 64 x 64 px

layout(binding = 0) uniform sampler2DArray o_r_layers;  // RG32F: o_ij, frontel radius
layout(std430, binding = 0) writeonly buffer Partials { float partials[]; };

uniform ivec2 image_size;
uniform float pixel_scale;  // 1 / (fx fy)

shared float sums[256];

#include "scorer_gain.glsl"

void main() {
  const ivec2 origin = ivec2(gl_WorkGroupID.xy) * (16 * kPixelsPerThread) + ivec2(gl_LocalInvocationID.xy);
  const int layer = int(gl_WorkGroupID.z);
  float sum = 0.0;
  for (int a = 0; a < kPixelsPerThread; ++a) {
    for (int b = 0; b < kPixelsPerThread; ++b) {
      const ivec2 pixel = origin + 16 * ivec2(b, a);
      if (pixel.x >= image_size.x || pixel.y >= image_size.y) continue;
      const vec2 o_r = texelFetch(o_r_layers, ivec3(pixel, layer), 0).rg;
      if (o_r.x < 0.0) sum += PixelGain(-o_r.x, o_r.y, pixel_scale);
    }
  }
  const uint index = gl_LocalInvocationIndex;
  sums[index] = sum;
  barrier();
  for (uint stride = 128u; stride > 0u; stride >>= 1) {
    if (index < stride) sums[index] += sums[index + stride];
    barrier();
  }
  if (index == 0u) {
    const uint tiles = gl_NumWorkGroups.x * gl_NumWorkGroups.y;
    partials[layer * tiles + gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = sums[0];
  }
}
