#version 450 core
// frontel-scorer gl backend: one view's gain = the sum of its output's
// tile partial sums (scorer_reduce.comp); one work group per output.

layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Partials { float partials[]; };
layout(std430, binding = 1) writeonly buffer Gains { float gains[]; };
layout(std430, binding = 4) readonly buffer Outputs { ivec4 outputs[]; };

uniform int tiles_per_view;

shared float sums[256];

void main() {
  const int index_out = int(gl_WorkGroupID.x);
  const uint index = gl_LocalInvocationIndex;
  float sum = 0.0;
  for (int t = int(index); t < tiles_per_view; t += 256) sum += partials[index_out * tiles_per_view + t];
  sums[index] = sum;
  barrier();
  for (uint stride = 128u; stride > 0u; stride >>= 1) {
    if (index < stride) sums[index] += sums[index + stride];
    barrier();
  }
  if (index == 0u) gains[outputs[index_out].w] = sums[0];
}
