#version 450 core
// frontel-scorer gl backend: the gain of eq. 14-17 per tile of each view's
// image, the sum over frontel pixels of PixelGain (scorer_gain.glsl). A
// view's pixel (u, v) is its image layer's pixel (u, v), or with roll
// sharing the big pixel its roll's lookup names (roll_groups.h).
// One work group per kTile x kTile tile and output writes one partial sum.

layout(local_size_x = 16, local_size_y = 16) in;
const int kPixelsPerThread = 4;  // per axis: a group covers 64 x 64 px

layout(binding = 0) uniform sampler2DArray o_r_layers;  // RG32F: o_ij, frontel radius
layout(std430, binding = 0) writeonly buffer Partials { float partials[]; };
// Per output: layer, first lookup entry (-1: none), big image width, gains index.
layout(std430, binding = 4) readonly buffer Outputs { ivec4 outputs[]; };
layout(std430, binding = 5) readonly buffer Lookups { int lookup[]; };

uniform ivec2 image_size;  // the camera's
uniform float pixel_scale;  // 1 / (fx fy)
uniform int first_output;   // outputs index of work group z = 0

shared float sums[256];

#include "scorer_gain.glsl"

void main() {
  const ivec2 origin = ivec2(gl_WorkGroupID.xy) * (16 * kPixelsPerThread) + ivec2(gl_LocalInvocationID.xy);
  const int index_out = first_output + int(gl_WorkGroupID.z);
  const ivec4 output_of = outputs[index_out];
  float sum = 0.0;
  for (int a = 0; a < kPixelsPerThread; ++a) {
    for (int b = 0; b < kPixelsPerThread; ++b) {
      ivec2 pixel = origin + 16 * ivec2(b, a);
      if (pixel.x >= image_size.x || pixel.y >= image_size.y) continue;
      if (output_of.y >= 0) {
        const int k = lookup[output_of.y + pixel.y * image_size.x + pixel.x];
        pixel = ivec2(k % output_of.z, k / output_of.z);
      }
      const vec2 o_r = texelFetch(o_r_layers, ivec3(pixel, output_of.x), 0).rg;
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
    partials[index_out * tiles + gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = sums[0];
  }
}
