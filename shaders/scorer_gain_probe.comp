#version 450 core
// Test probe (test/scorer/gain_glsl_test.cc): scorer_gain.glsl's PixelGain
// of each input (z, r, pixel_scale), read back and compared with the C++ one.

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Inputs { vec4 inputs[]; };
layout(std430, binding = 1) writeonly buffer Outputs { float outputs[]; };

uniform int count;

#include "scorer_gain.glsl"

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= uint(count)) return;
  outputs[i] = PixelGain(inputs[i].x, inputs[i].y, inputs[i].z);
}
