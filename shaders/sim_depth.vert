#version 450 core
// frontel-sim depth camera: object vertices -> camera frame C (x right,
// y down, z forward) -> clip space (DepthRenderer::ClipFromCamera).

layout(location = 0) in vec3 p_O;

uniform mat4 X_CO;         // object O -> camera C
uniform mat4 clip_from_C;  // pinhole projection, pixel centres exact

out float z_C;

void main() {
  const vec4 p_C = X_CO * vec4(p_O, 1.0);
  z_C = p_C.z;  // affine on the triangle: perspective-correct interpolation is exact
  gl_Position = clip_from_C * p_C;
}
