#include "frontel/gl/gl_context.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "frontel/gl/gl_headers.h"
#include "frontel/common/resources.h"

namespace frontel::gl {
namespace {

std::string EglErrorName(EGLint error) {
  switch (error) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default: {
      std::ostringstream s;
      s << "EGL error 0x" << std::hex << error;
      return s.str();
    }
  }
}

[[noreturn]] void ThrowEgl(const std::string& what) {
  throw std::runtime_error("EGL: " + what + " failed: " + EglErrorName(eglGetError()));
}

template <class F>
F EglProc(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

bool HasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  std::istringstream words(list);
  for (std::string w; words >> w;) {
    if (w == name) return true;
  }
  return false;
}

// One EGLDisplay per device is shared by every context in the process, so
// eglTerminate waits for the last context on it.
std::mutex display_mutex;
std::map<EGLDisplay, int>& DisplayUsers() {
  static std::map<EGLDisplay, int> users;
  return users;
}

EGLDisplay OpenDisplay(bool allow_software, std::string& platform, bool& hardware) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_display = EglProc<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (get_display == nullptr) throw std::runtime_error("EGL: eglGetPlatformDisplayEXT is missing");
  if (HasExtension(client, "EGL_EXT_platform_device")) {
    auto query_devices = EglProc<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    auto query_string = EglProc<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
    EGLint count = 0;
    EGLDeviceEXT devices[16];
    if (query_devices != nullptr && query_string != nullptr && query_devices(16, devices, &count)) {
      for (EGLint i = 0; i < count; ++i) {
        const char* device_extensions = query_string(devices[i], EGL_EXTENSIONS);
        if (HasExtension(device_extensions, "EGL_MESA_device_software")) continue;
        EGLDisplay display = get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (display == EGL_NO_DISPLAY || !eglInitialize(display, nullptr, nullptr)) continue;
        platform = "EGL device " + std::to_string(i);
        hardware = true;
        return display;
      }
    }
  }
  if (!allow_software)
    throw std::runtime_error("EGL: no hardware device found and software rendering not allowed");
  if (!HasExtension(client, "EGL_MESA_platform_surfaceless")) {
    throw std::runtime_error("EGL: no hardware device and no EGL_MESA_platform_surfaceless");
  }
  EGLDisplay display = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) ThrowEgl("eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA)");
  if (!eglInitialize(display, nullptr, nullptr)) ThrowEgl("eglInitialize (surfaceless)");
  platform = "Mesa surfaceless";
  hardware = false;
  return display;
}

const char* GlErrorName(GLenum error) {
  switch (error) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "unknown GL error";
  }
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("shader file not found: " + path.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void Expand(const std::filesystem::path& dir, const std::string& file, std::set<std::string>& seen,
            std::ostringstream& out) {
  if (!seen.insert(file).second) return;
  static const std::regex include_line(R"(^\s*#include\s+\"([^\"]+)\"\s*$)");
  std::istringstream in(ReadFile(dir / file));
  std::smatch match;
  for (std::string line; std::getline(in, line);) {
    if (std::regex_match(line, match, include_line)) {
      Expand(dir, match[1].str(), seen, out);
    } else {
      out << line << '\n';
    }
  }
}

GLuint CompileStage(GLenum stage, const std::string& source, const std::string& name) {
  const GLuint shader = glCreateShader(stage);
  CheckGl("glCreateShader", __FILE__, __LINE__);
  const char* text = source.c_str();
  FRONTEL_GL(glShaderSource(shader, 1, &text, nullptr));
  FRONTEL_GL(glCompileShader(shader));
  GLint ok = GL_FALSE;
  FRONTEL_GL(glGetShaderiv(shader, GL_COMPILE_STATUS, &ok));
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(std::max(length, 1), '\0');
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    glDeleteShader(shader);
    throw std::runtime_error("GLSL compile error in " + name + ":\n" + log);
  }
  return shader;
}

}  // namespace

EglContext::EglContext(bool allow_software) {
  std::string platform;
  EGLDisplay display;
  {
    std::lock_guard lock(display_mutex);
    display = OpenDisplay(allow_software, platform, hardware_);
    ++DisplayUsers()[display];
  }
  display_ = display;
  try {
    if (!eglBindAPI(EGL_OPENGL_API)) ThrowEgl("eglBindAPI(EGL_OPENGL_API)");
    // EGL_SURFACE_TYPE defaults to EGL_WINDOW_BIT, which a surfaceless display lacks.
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLConfig config;
    EGLint configs = 0;
    if (!eglChooseConfig(display, config_attributes, &config, 1, &configs)) ThrowEgl("eglChooseConfig");
    if (configs < 1) throw std::runtime_error("EGL: no config with EGL_OPENGL_BIT");
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                         4,
                                         EGL_CONTEXT_MINOR_VERSION,
                                         5,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                         EGL_NONE};
    context_ = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
    if (context_ == EGL_NO_CONTEXT) ThrowEgl("eglCreateContext(OpenGL 4.5 core)");
    MakeCurrent();
  } catch (...) {
    Release();
    throw;
  }
  const auto str = [](GLenum name) {
    const auto* s = glGetString(name);
    return std::string(s ? reinterpret_cast<const char*>(s) : "?");
  };
  renderer_ = str(GL_RENDERER);
  description_ = renderer_ + " (" + str(GL_VERSION) + ") via " + platform;
  // A device without EGL_MESA_device_software can still be served by a
  // software rasterizer (e.g. Mesa's swrast device): trust the renderer too.
  hardware_ = hardware_ && !IsSoftwareRenderer(renderer_);
}

bool IsSoftwareRenderer(const std::string& renderer) {
  std::string lower = renderer;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* name : {"llvmpipe", "softpipe", "swiftshader", "swrast"}) {
    if (lower.find(name) != std::string::npos) return true;
  }
  return false;
}

EglContext::~EglContext() { Release(); }

void EglContext::Release() {
  if (display_ == nullptr) return;
  if (context_ != nullptr) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    context_ = nullptr;
  }
  std::lock_guard lock(display_mutex);
  if (--DisplayUsers()[display_] == 0) {
    DisplayUsers().erase(display_);
    eglTerminate(display_);
  }
  display_ = nullptr;
}

void EglContext::MakeCurrent() {
  if (eglGetCurrentContext() == context_) return;
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    ThrowEgl("eglMakeCurrent (surfaceless)");
}

std::string FindShaderDir(const std::string& explicit_dir) {
  return FindResourceDir(explicit_dir, "FRONTEL_SHADER_DIR", "shaders");
}

std::string LoadShaderSource(const std::string& dir, const std::string& file) {
  std::set<std::string> seen;
  std::ostringstream out;
  Expand(dir, file, seen, out);
  return out.str();
}

void CheckGl(const char* call, const char* file, int line) {
  const GLenum error = glGetError();
  if (error == GL_NO_ERROR) return;
  std::string errors = GlErrorName(error);
  for (GLenum more = glGetError(); more != GL_NO_ERROR; more = glGetError())
    errors += std::string(", ") + GlErrorName(more);
  throw std::runtime_error(std::string("GL: ") + call + " failed with " + errors + " at " +
                           std::filesystem::path(file).filename().string() + ":" + std::to_string(line));
}

namespace {

// Links the compiled stages (deleting them) into a program; throws with the log.
GLuint LinkProgram(const std::vector<GLuint>& stages, const std::string& name) {
  const GLuint id = glCreateProgram();
  CheckGl("glCreateProgram", __FILE__, __LINE__);
  for (GLuint stage : stages) FRONTEL_GL(glAttachShader(id, stage));
  FRONTEL_GL(glLinkProgram(id));
  for (GLuint stage : stages) glDeleteShader(stage);
  GLint ok = GL_FALSE;
  FRONTEL_GL(glGetProgramiv(id, GL_LINK_STATUS, &ok));
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetProgramiv(id, GL_INFO_LOG_LENGTH, &length);
    std::string log(std::max(length, 1), '\0');
    glGetProgramInfoLog(id, length, nullptr, log.data());
    glDeleteProgram(id);
    throw std::runtime_error("GLSL link error in " + name + ":\n" + log);
  }
  return id;
}

}  // namespace

GlProgram::GlProgram(const std::string& dir, const std::string& vertex_file, const std::string& fragment_file)
    : name_(vertex_file + " + " + fragment_file) {
  const GLuint vertex = CompileStage(GL_VERTEX_SHADER, LoadShaderSource(dir, vertex_file), vertex_file);
  GLuint fragment = 0;
  try {
    fragment = CompileStage(GL_FRAGMENT_SHADER, LoadShaderSource(dir, fragment_file), fragment_file);
  } catch (...) {
    glDeleteShader(vertex);
    throw;
  }
  id_ = LinkProgram({vertex, fragment}, name_);
}

GlProgram::GlProgram(const std::string& dir, const std::string& compute_file) : name_(compute_file) {
  id_ = LinkProgram({CompileStage(GL_COMPUTE_SHADER, LoadShaderSource(dir, compute_file), compute_file)},
                    name_);
}

GlProgram::~GlProgram() {
  if (id_ != 0) glDeleteProgram(id_);
}

void GlProgram::Use() const { FRONTEL_GL(glUseProgram(id_)); }

int GlProgram::Uniform(const char* name) const {
  const GLint location = glGetUniformLocation(id_, name);
  CheckGl("glGetUniformLocation", __FILE__, __LINE__);
  if (location < 0) throw std::runtime_error("GL program " + name_ + " has no active uniform '" + name + "'");
  return location;
}

}  // namespace frontel::gl
