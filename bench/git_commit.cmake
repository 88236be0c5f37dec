# Writes OUT (a one-line header: #define QUATVK_GIT_COMMIT "<commit>[-dirty]") for the source tree
# SRC, run at every build by the quatvk_git_commit target (bench/CMakeLists.txt), so the bench's
# header names the commit that was built, not the one CMake was configured at. The file is
# rewritten only when its text changes, so an unchanged commit recompiles nothing.
set(commit "unknown")
if(GIT)
  execute_process(COMMAND ${GIT} rev-parse HEAD WORKING_DIRECTORY ${SRC}
                  OUTPUT_VARIABLE c OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
  if(rc EQUAL 0)
    execute_process(COMMAND ${GIT} status --porcelain --untracked-files=no WORKING_DIRECTORY ${SRC}
                    OUTPUT_VARIABLE dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    set(commit "${c}")
    if(dirty)
      string(APPEND commit "-dirty")
    endif()
  endif()
endif()
set(text "#define QUATVK_GIT_COMMIT \"${commit}\"\n")
set(old "")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUT} "${text}")
endif()
