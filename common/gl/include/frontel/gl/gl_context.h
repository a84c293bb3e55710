#pragma once
// Headless OpenGL 4.5 core through EGL, and GLSL programs loaded at run time
// from the shader folder (STYLE.md item 5). Shared by every GL pass (the
// simulator's depth camera, the scorer's gl backend); every GL and EGL call is checked and a failure throws
// std::runtime_error with the call, the error and, for shaders, the log.

#include <string>

namespace frontel::gl {

/// An EGL display + OpenGL 4.5 core context with no surface (render into
/// FBOs). Prefers a hardware device (EGL_EXT_platform_device, e.g. NVIDIA),
/// else Mesa's surfaceless platform (llvmpipe). Use from one thread; call
/// MakeCurrent() before GL work when several contexts share the thread.
class EglContext {
 public:
  /// allow_software: accept a software device (llvmpipe); else throw when
  /// no hardware device is found.
  explicit EglContext(bool allow_software = true);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  void MakeCurrent();
  /// "GL_RENDERER (GL_VERSION) via <platform>".
  const std::string& description() const { return description_; }
  /// GL_RENDERER alone (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
  const std::string& renderer() const { return renderer_; }
  /// True for a hardware EGL device whose GL_RENDERER is no software
  /// rasterizer (llvmpipe, softpipe, SwiftShader), e.g. an NVIDIA GPU.
  bool hardware() const { return hardware_; }

 private:
  void Release();

  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string description_;
  std::string renderer_;
  bool hardware_ = false;
};

/// The shader folder: explicit if given, else $FRONTEL_SHADER_DIR, else
/// ./shaders, else the nearest shaders/ above the executable.
std::string FindShaderDir(const std::string& explicit_dir = "");

/// A stage's source with every `#include "name.glsl"` line replaced by that
/// file (from the same folder, recursively, each file once).
std::string LoadShaderSource(const std::string& dir, const std::string& file);

/// True when a GL_RENDERER string names a software rasterizer.
bool IsSoftwareRenderer(const std::string& renderer);

/// A linked vertex + fragment program, or a compute program.
class GlProgram {
 public:
  GlProgram(const std::string& dir, const std::string& vertex_file, const std::string& fragment_file);
  /// A compute program from one `.comp` file.
  GlProgram(const std::string& dir, const std::string& compute_file);
  ~GlProgram();
  GlProgram(const GlProgram&) = delete;
  GlProgram& operator=(const GlProgram&) = delete;

  unsigned id() const { return id_; }
  void Use() const;
  /// Location of an active uniform; throws naming it when the program has none.
  int Uniform(const char* name) const;

 private:
  unsigned id_ = 0;
  std::string name_;
};

/// Throws when glGetError reports an error after `call`.
void CheckGl(const char* call, const char* file, int line);

}  // namespace frontel::gl

/// Runs one GL call and checks glGetError right after it.
#define FRONTEL_GL(call)                                \
  do {                                                  \
    call;                                               \
    ::frontel::gl::CheckGl(#call, __FILE__, __LINE__); \
  } while (0)
