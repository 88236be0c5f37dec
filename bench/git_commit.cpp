// The git commit of the source tree, written at build time into generated/git_commit.h by
// bench/git_commit.cmake (bench/CMakeLists.txt, target quatvk_git_commit).
#include "git_commit.h"

#ifndef QUATVK_GIT_COMMIT
#define QUATVK_GIT_COMMIT "unknown"
#endif

namespace quatvk::bench {
const char* gitCommit() { return QUATVK_GIT_COMMIT; }
}  // namespace quatvk::bench
