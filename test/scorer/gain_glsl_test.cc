// The gain formula exists once per language: frontel::PixelGain (C++) and
// shaders/scorer_gain.glsl (GLSL). This test runs the GLSL one on the GPU
// (llvmpipe here) over inputs on both sides of the min and holds it to the
// C++ one within float rounding.

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "frontel/common/gain.h"
#include "frontel/gl/gl_context.h"
#include "frontel/gl/gl_headers.h"

namespace frontel {
namespace {

TEST(GainGlsl, TheShaderGainEqualsTheCppGain) {
  gl::EglContext context;
  context.MakeCurrent();
  const gl::GlProgram probe(gl::FindShaderDir(), "scorer_gain_probe.comp");

  // Depths 0.2-6 m, frontel radii 0.5-10 mm, focal lengths 300-1000 px: the
  // pixel's footprint is both smaller and larger than the disk.
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> z(0.2f, 6.0f), r(0.0005f, 0.01f), f(300.0f, 1000.0f);
  const int n = 4096;
  std::vector<float> inputs;
  std::vector<double> expected;
  int capped = 0;
  for (int i = 0; i < n; ++i) {
    const float zi = z(rng), ri = r(rng), fi = f(rng);
    const float scale = 1.0f / (fi * fi);
    inputs.insert(inputs.end(), {zi, ri, scale, 0.0f});
    expected.push_back(PixelGain(zi, ri, scale));
    capped += expected.back() < static_cast<double>(zi) * zi * scale ? 1 : 0;
  }
  ASSERT_GT(capped, n / 10) << "too few inputs where the disk caps the gain";
  ASSERT_LT(capped, n - n / 10) << "too few inputs where the pixel's footprint is the gain";

  GLuint buffers[2];
  FRONTEL_GL(glCreateBuffers(2, buffers));
  FRONTEL_GL(glNamedBufferData(buffers[0], static_cast<GLsizeiptr>(inputs.size() * sizeof(float)), inputs.data(),
                               GL_STATIC_DRAW));
  FRONTEL_GL(glNamedBufferData(buffers[1], static_cast<GLsizeiptr>(n * sizeof(float)), nullptr, GL_DYNAMIC_READ));
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffers[0]));
  FRONTEL_GL(glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, buffers[1]));
  probe.Use();
  FRONTEL_GL(glProgramUniform1i(probe.id(), probe.Uniform("count"), n));
  FRONTEL_GL(glDispatchCompute(static_cast<GLuint>((n + 63) / 64), 1, 1));
  FRONTEL_GL(glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT));
  std::vector<float> outputs(n);
  FRONTEL_GL(glGetNamedBufferSubData(buffers[1], 0, static_cast<GLsizeiptr>(n * sizeof(float)), outputs.data()));
  FRONTEL_GL(glDeleteBuffers(2, buffers));

  // Float arithmetic on the GPU: a few ulp of the double result.
  int worst = 0;
  for (int i = 0; i < n; ++i) {
    if (std::abs(outputs[i] - expected[i]) > std::abs(outputs[worst] - expected[worst])) worst = i;
    ASSERT_NEAR(outputs[i], expected[i], 1e-6 * expected[i]) << "input " << i << ": z " << inputs[4 * i]
                                                             << " r " << inputs[4 * i + 1];
  }
  std::printf("worst |glsl - c++| %.3g (of %.3g) over %d inputs, %d capped by the disk\n",
              std::abs(outputs[worst] - expected[worst]), expected[worst], n, capped);
}

}  // namespace
}  // namespace frontel
