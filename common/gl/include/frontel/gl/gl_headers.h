#pragma once
// GL 4.5 core prototypes, linked straight from libOpenGL (glvnd exports every
// core entry point, on Mesa and NVIDIA alike): no loader needed.
#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>
