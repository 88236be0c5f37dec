// The git commit of the source tree, embedded when CMake configured the build (bench/CMakeLists.txt).
#ifndef QUATVK_GIT_COMMIT
#define QUATVK_GIT_COMMIT "unknown"
#endif

namespace quatvk::bench {
const char* gitCommit() { return QUATVK_GIT_COMMIT; }
}  // namespace quatvk::bench
