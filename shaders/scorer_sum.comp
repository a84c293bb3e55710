#version 450 core
// frontel-scorer gl backend: one view's gain = the sum of its tiles'
// partial sums (scorer_reduce.comp); one work group per view of the batch.

layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Partials { float partials[]; };
layout(std430, binding = 1) buffer Gains { float gains[]; };

uniform int tiles_per_view;
uniform int first_view;  // gains index of this batch's layer 0

shared float sums[256];

void main() {
  const int layer = int(gl_WorkGroupID.x);
  const uint index = gl_LocalInvocationIndex;
  float sum = 0.0;
  for (int t = int(index); t < tiles_per_view; t += 256) sum += partials[layer * tiles_per_view + t];
  sums[index] = sum;
  barrier();
  for (uint stride = 128u; stride > 0u; stride >>= 1) {
    if (index < stride) sums[index] += sums[index + stride];
    barrier();
  }
  if (index == 0u) gains[first_view + layer] = sums[0];
}
