#pragma once
// The paper's virtual sensor (scorer::PaperVirtualCamera(): 560x540, F = 528,
// 0.5-4 m) at a quarter of its resolution, for fast scorer tests.

#include "frontel/common/camera.h"
#include "frontel/scorer/cpu_splatter.h"

namespace frontel::scorer::test {

inline PinholeCamera QuarterCamera() {
  PinholeCamera camera = PaperVirtualCamera();
  camera.width = 140;
  camera.height = 135;
  camera.fx = camera.fy = 132;
  camera.cx = 69.5;
  camera.cy = 67;
  return camera;
}

}  // namespace frontel::scorer::test
