#version 450 core
// frontel-sim depth camera: depth z along the optical axis, 0 outside the
// sensor's range (the nearest surface still occludes what lies behind it).

in float z_C;

uniform float min_range_m;
uniform float max_range_m;

layout(location = 0) out float depth_z;

void main() {
  depth_z = (z_C >= min_range_m && z_C <= max_range_m) ? z_C : 0.0;
}
