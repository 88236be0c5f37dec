# quatvk_bench_lib: the measurement machinery of `quatvk bench` (always built: the CLI links it).
# GLM and Eigen are the CPU baselines; nlohmann-json writes the JSON.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Git QUIET)
# The commit is read at build time (bench/git_commit.cmake), not when CMake configured the tree.
add_custom_target(quatvk_git_commit
  COMMAND ${CMAKE_COMMAND} -DGIT=${GIT_EXECUTABLE} -DSRC=${CMAKE_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/git_commit.h -P ${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/git_commit.h
  COMMENT "git commit for the bench header" VERBATIM)
# bench/lib/: the runner, the report (JSON, SVG), the fixed costs and one file per case family (the
# element-wise cases from the catalog host/src/catalog/elementwise.def).
add_library(quatvk_bench_lib STATIC lib/runner.cpp lib/fixed_costs.cpp lib/report.cpp lib/svg.cpp lib/cases.cpp
            lib/cases_elementwise.cpp lib/cases_slerp.cpp lib/cases_align.cpp lib/cases_ransac.cpp
            lib/cases_align_irls.cpp lib/cases_skin.cpp lib/cases_pose.cpp git_commit.cpp)
add_dependencies(quatvk_bench_lib quatvk_git_commit)
target_include_directories(quatvk_bench_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated
                           ${CMAKE_SOURCE_DIR}/host/src ${CMAKE_SOURCE_DIR})  # the catalog, shaders/ops.h
target_include_directories(quatvk_bench_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(quatvk_bench_lib PUBLIC quatvk nlohmann_json::nlohmann_json PRIVATE Eigen3::Eigen)
target_compile_options(quatvk_bench_lib PRIVATE ${QUATVK_WARNINGS})
target_link_libraries(quatvk_cli_lib PUBLIC quatvk_bench_lib)

# The old bench programs, now thin wrappers over the library (never part of ctest).
if(QUATVK_BUILD_BENCH)
  foreach(spec "bench_convert|to_matrix,rotate" "bench_slerp|slerp,nlerp,tracks"
               "bench_align|align,align_groups,align_groups_ragged,mean,mean_groups")
    string(REPLACE "|" ";" parts "${spec}")
    list(GET parts 0 name)
    list(GET parts 1 ops)
    add_executable(${name} bench_wrapper.cpp)
    target_link_libraries(${name} PRIVATE quatvk_bench_lib quatvk_cli_lib)  # cli_lib: the output writer
    target_compile_definitions(${name} PRIVATE QUATVK_BENCH_NAME="${name}" QUATVK_BENCH_OPS="${ops}")
  endforeach()
endif()
