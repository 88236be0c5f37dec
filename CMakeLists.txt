cmake_minimum_required(VERSION 3.20)
project(quatvk VERSION 0.13.0 LANGUAGES C CXX)  # the one place the version is set (CHANGELOG.md)

option(QUATVK_BUILD_TESTS "Build the Catch2 test suite" ON)
option(QUATVK_BUILD_BENCH "Build the benchmarks in bench/" ON)
# OFF, ON (AddressSanitizer + UndefinedBehaviorSanitizer) or "thread" (ThreadSanitizer).
set(QUATVK_SANITIZE OFF CACHE STRING "Sanitizers: OFF, ON (address + undefined) or thread")
if(QUATVK_SANITIZE STREQUAL "thread")
  set(QUATVK_SANITIZE_FLAGS -fsanitize=thread)
elseif(QUATVK_SANITIZE)
  set(QUATVK_SANITIZE_FLAGS -fsanitize=address,undefined)
endif()
option(QUATVK_WERROR "Treat compiler warnings as errors" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/Shaders.cmake)

find_package(Vulkan REQUIRED)           # headers (libvulkan-dev); the loader is opened by volk at run time
find_path(VOLK_INCLUDE_DIR volk.h PATHS /usr/include REQUIRED)
find_file(VOLK_SOURCE volk.c PATHS ${VOLK_INCLUDE_DIR} REQUIRED NO_DEFAULT_PATH)
find_package(Threads REQUIRED)

set(QUATVK_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wno-missing-field-initializers)
if(QUATVK_WERROR)
  list(APPEND QUATVK_WARNINGS -Werror)
endif()
if(QUATVK_SANITIZE_FLAGS)
  add_compile_options(${QUATVK_SANITIZE_FLAGS} -fno-omit-frame-pointer)
  if(NOT QUATVK_SANITIZE STREQUAL "thread")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  add_link_options(${QUATVK_SANITIZE_FLAGS})
endif()

# ---- shaders: compiled at build time, embedded as generated headers -------------------------------
# Kernels with a fast and a plain variant (shaders/io.glsl) are compiled from one source by defines.
set(QVK_SH ${CMAKE_CURRENT_SOURCE_DIR}/shaders)
file(GLOB QUATVK_SHADERS CONFIGURE_DEPENDS ${QVK_SH}/*.comp)
list(REMOVE_ITEM QUATVK_SHADERS ${QVK_SH}/convert.comp ${QVK_SH}/slerp_pairs.comp ${QVK_SH}/slerp_tracks.comp)
# convert.comp: one kernel per element-wise operation and variant (convert_<op>, convert_<op>_plain),
# in the QVK_OP_* numbering of shaders/ops.h, read from its #define lines (host/src/ops/elementwise.cpp
# relies on the order; host/src/catalog/catalog.hpp checks ops.h against the catalog).
file(STRINGS ${QVK_SH}/ops.h QVK_OP_LINES REGEX "^#define QVK_OP_[A-Z0-9_]+ [0-9]+$")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${QVK_SH}/ops.h)
set(QVK_CONVERT_OPS)
foreach(line IN LISTS QVK_OP_LINES)
  string(REGEX REPLACE "^#define QVK_OP_([A-Z0-9_]+) ([0-9]+)$" "\\1;\\2" def "${line}")
  list(GET def 0 name)
  list(GET def 1 id)
  if(name STREQUAL "COUNT")
    set(QVK_OP_COUNT ${id})
    continue()
  endif()
  list(LENGTH QVK_CONVERT_OPS index)
  if(NOT id EQUAL index)
    message(FATAL_ERROR "shaders/ops.h: QVK_OP_${name} is ${id}, expected ${index} (ids in order from 0)")
  endif()
  string(TOLOWER ${name} name)
  list(APPEND QVK_CONVERT_OPS ${name})
endforeach()
list(LENGTH QVK_CONVERT_OPS index)
if(NOT DEFINED QVK_OP_COUNT OR NOT QVK_OP_COUNT EQUAL index)
  message(FATAL_ERROR "shaders/ops.h: QVK_OP_COUNT must be the number of QVK_OP_* ids (${index})")
endif()
# generated/shaders/convert_ops.inc lists them once more for C++ (QUATVK_CONVERT_OP(op), same order).
set(QVK_CONVERT_VARIANTS)
set(QVK_CONVERT_INC "")
foreach(op IN LISTS QVK_CONVERT_OPS)
  string(TOUPPER ${op} OP)
  list(APPEND QVK_CONVERT_VARIANTS VARIANT convert_${op} ${QVK_SH}/convert.comp QVK_FAST=1,QVK_OP=QVK_OP_${OP}
                                   VARIANT convert_${op}_plain ${QVK_SH}/convert.comp QVK_FAST=0,QVK_OP=QVK_OP_${OP})
  string(APPEND QVK_CONVERT_INC "QUATVK_CONVERT_OP(${op})\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/shaders/convert_ops.inc CONTENT "${QVK_CONVERT_INC}")
quatvk_compile_shaders(quatvk_shaders ${CMAKE_CURRENT_BINARY_DIR}/generated OUT_INCLUDE_DIR ${QUATVK_SHADERS}
  ${QVK_CONVERT_VARIANTS}
  VARIANT slerp ${QVK_SH}/slerp_pairs.comp QVK_FAST=1
  VARIANT slerp_plain ${QVK_SH}/slerp_pairs.comp QVK_FAST=0
  VARIANT slerp_tracks ${QVK_SH}/slerp_tracks.comp QVK_FAST=1
  VARIANT slerp_tracks_plain ${QVK_SH}/slerp_tracks.comp QVK_FAST=0)

# ---- the library ------------------------------------------------------------------------------------
file(GLOB_RECURSE QUATVK_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/src/*.cpp)
add_library(quatvk STATIC ${QUATVK_LIB_SOURCES} ${VOLK_SOURCE})
add_library(quatvk::quatvk ALIAS quatvk)
add_dependencies(quatvk quatvk_shaders)
target_include_directories(quatvk PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # shaders/ops.h: op ids shared with the GLSL
set_source_files_properties(${VOLK_SOURCE} PROPERTIES COMPILE_OPTIONS "-w")
target_compile_definitions(quatvk PRIVATE VK_NO_PROTOTYPES)
configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated_include/quatvk/version.hpp @ONLY)
target_include_directories(quatvk
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/host/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
         $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated_include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host/src ${CMAKE_CURRENT_BINARY_DIR}/generated ${VOLK_INCLUDE_DIR})
target_link_libraries(quatvk PRIVATE $<BUILD_INTERFACE:Vulkan::Headers> PUBLIC ${CMAKE_DL_LIBS} Threads::Threads)
target_compile_options(quatvk PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${QUATVK_WARNINGS}>)
set_target_properties(quatvk PROPERTIES EXPORT_NAME quatvk)
if(QUATVK_SANITIZE_FLAGS)
  # A sanitized static library needs the sanitizer runtimes wherever it is linked (also downstream).
  target_link_options(quatvk INTERFACE ${QUATVK_SANITIZE_FLAGS})
endif()

# ---- the demo: take generator, pipeline, plots and report (library-level, linked by the CLI) -------
find_package(nlohmann_json 3 REQUIRED)  # Debian nlohmann-json3-dev (header-only)
file(GLOB QUATVK_DEMO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/demo/*.cpp)
add_library(quatvk_demo STATIC ${QUATVK_DEMO_SOURCES})
target_include_directories(quatvk_demo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/host/demo)
target_link_libraries(quatvk_demo PUBLIC quatvk PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(quatvk_demo PRIVATE ${QUATVK_WARNINGS})

# ---- the command-line tool --------------------------------------------------------------------------
file(GLOB QUATVK_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/host/cli/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/host/cli/io/*.cpp)
list(FILTER QUATVK_CLI_SOURCES EXCLUDE REGEX "/main\\.cpp$")
add_library(quatvk_cli_lib STATIC ${QUATVK_CLI_SOURCES})
target_include_directories(quatvk_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/host/cli)
# catalog/catalog.hpp (header-only; the kinds of `quatvk convert`), with shaders/ops.h from the source root
target_include_directories(quatvk_cli_lib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(quatvk_cli_lib PUBLIC quatvk quatvk_demo)
target_compile_options(quatvk_cli_lib PRIVATE ${QUATVK_WARNINGS})
add_executable(quatvk_cli host/cli/main.cpp)
target_link_libraries(quatvk_cli PRIVATE quatvk_cli_lib)
set_target_properties(quatvk_cli PROPERTIES OUTPUT_NAME quatvk)
target_compile_options(quatvk_cli PRIVATE ${QUATVK_WARNINGS})

# ---- install + CMake package ------------------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS quatvk EXPORT quatvkTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS quatvk_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY host/include/quatvk DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated_include/quatvk/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quatvk)
install(EXPORT quatvkTargets NAMESPACE quatvk:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quatvk)
configure_package_config_file(cmake/quatvkConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/quatvkConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quatvk)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/quatvkConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/quatvkConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/quatvkConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quatvk)

if(QUATVK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)   # quatvk_bench_lib always (the CLI's `bench`); the bench_* programs if QUATVK_BUILD_BENCH
# ---- the Python module quatvk (pybind11; QUATVK_BUILD_PYTHON, default ON where found) -------------
add_subdirectory(python)


# ---- fuzzing (libFuzzer; clang only; scripts/fuzz.sh builds and runs the targets) ----------------------
option(QUATVK_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(QUATVK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---- tools (the coefficient fit behind shaders/slerp.glsl; not part of the build by default) ------
option(QUATVK_BUILD_TOOLS "Build the programs in tools/ (fit_slerp_poly: refits the SLERP polynomial)" OFF)
if(QUATVK_BUILD_TOOLS)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  add_executable(fit_slerp_poly tools/fit_slerp_poly.cpp)
  target_link_libraries(fit_slerp_poly PRIVATE Eigen3::Eigen)
  # Paired timings of the staging path (docs/design/architecture.md, "Data path").
  add_executable(staging_bench tools/staging_bench.cpp)
  target_link_libraries(staging_bench PRIVATE quatvk)
  target_include_directories(staging_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host/src ${CMAKE_CURRENT_BINARY_DIR}/generated ${VOLK_INCLUDE_DIR})
  target_compile_definitions(staging_bench PRIVATE VK_NO_PROTOTYPES QVK_HAS_RING)
endif()
