// Preloaded into every process of the sanitize test run (./frontel test
// --sanitize): dlclose does nothing, so shared objects opened at run time stay
// mapped until exit. LeakSanitizer then sees the memory a GL or camera driver
// (Mesa's llvmpipe through EGL, OpenNI2's drivers) keeps in its globals as
// held, not leaked: after a real dlclose those globals are unmapped and each
// such block is reported, from a module it can no longer name.
extern "C" int dlclose(void* handle) {
  (void)handle;
  return 0;
}
