find_package(Catch2 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)   # test-only independent reference
include(Catch)

file(GLOB QUATVK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# A ThreadSanitizer build (scripts/quick.sh tsan) runs only the concurrency tests: build just the
# files that hold them (found by their names, so a new "threads:" test is never left out).
set(QUATVK_TSAN_TEST_REGEX "TEST_CASE\\(\"(threads:|table reader: CSV|table writer: CSV|csv parse:)")
if(QUATVK_SANITIZE STREQUAL "thread")
  set(tsan_sources)
  foreach(src IN LISTS QUATVK_TEST_SOURCES)
    file(STRINGS ${src} hits REGEX "${QUATVK_TSAN_TEST_REGEX}")
    if(hits)
      list(APPEND tsan_sources ${src})
    endif()
  endforeach()
  set(QUATVK_TEST_SOURCES ${tsan_sources})
endif()
add_executable(quatvk_tests main.cpp support.cpp ${QUATVK_TEST_SOURCES})
# main.cpp holds Catch2's whole runner (CATCH_CONFIG_RUNNER): its speed does not matter, its compile
# time does (39 s at -O1 under ASan + UBSan, the longest file of that build); the last -O wins.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS "-O0")
target_link_libraries(quatvk_tests PRIVATE quatvk quatvk_cli_lib Catch2::Catch2 Eigen3::Eigen Vulkan::Headers)
target_include_directories(quatvk_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/host/src ${CMAKE_SOURCE_DIR}
                           ${CMAKE_BINARY_DIR}/generated ${VOLK_INCLUDE_DIR})
target_compile_definitions(quatvk_tests PRIVATE VK_NO_PROTOTYPES
  QUATVK_CLI_PATH="$<TARGET_FILE:quatvk_cli>"
  QUATVK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  QUATVK_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(quatvk_tests quatvk_cli)
find_package(ZLIB REQUIRED)  # demo_cli_test decodes Chromium's screenshot
target_link_libraries(quatvk_tests PRIVATE quatvk_demo nlohmann_json::nlohmann_json ZLIB::ZLIB)  # the demo's tests (demo_*_test.cpp)

# Exit code 77 = no Vulkan device: CTest reports the test as skipped, never as passed.
# (scripts/quick.sh sets LP_NUM_THREADS=1 so that ctest -j does not oversubscribe the cores.)
# catch_discover_tests splits list values, so each run gets exactly one environment variable.
# A test whose name Catch cannot match (a ';' in a TEST_CASE name splits it into CTest entries that
# select nothing) would pass without running: "No test cases matched" fails it instead.
catch_discover_tests(quatvk_tests PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "QUATVK_VALIDATION=1"
  FAIL_REGULAR_EXPRESSION "No test cases matched")
# The GPU tests once more with synchronization validation on (Context enables it through
# VkValidationFeaturesEXT when QUATVK_SYNC_VALIDATION=1; layer 1.3.239 also reads VK_LAYER_ENABLES).
catch_discover_tests(quatvk_tests TEST_SPEC "[gpu]" TEST_PREFIX "syncval:"
  PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "QUATVK_SYNC_VALIDATION=1" FAIL_REGULAR_EXPRESSION "No test cases matched")

# The installed package: cmake --install, then a downstream project with find_package(quatvk).
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DBIN=${CMAKE_BINARY_DIR} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DVERSION=${PROJECT_VERSION}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES ENVIRONMENT "LP_NUM_THREADS=1" TIMEOUT 300)

# Test-only shaders (tests/shaders/*.comp), compiled into the test program, not the library:
# each becomes tests/shaders/<name>.spv.h (const uint32_t quatvk_spv_<name>[]) under the build
# tree, run through vk::ShaderId::test. They include the library's GLSL from shaders/.
file(GLOB QUATVK_TEST_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.comp)
set(QUATVK_TEST_SPV)
foreach(src IN LISTS QUATVK_TEST_SHADERS)
  get_filename_component(name ${src} NAME_WE)
  set(hdr ${CMAKE_CURRENT_BINARY_DIR}/generated/tests/shaders/${name}.spv.h)
  add_custom_command(OUTPUT ${hdr}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated/tests/shaders
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet -g0 -I${CMAKE_SOURCE_DIR}/shaders
            --vn quatvk_spv_${name} --depfile ${hdr}.d -o ${hdr} ${src}
    MAIN_DEPENDENCY ${src} DEPFILE ${hdr}.d COMMENT "glslang tests/shaders/${name}.comp" VERBATIM)
  list(APPEND QUATVK_TEST_SPV ${hdr})
endforeach()
add_custom_target(quatvk_test_shaders DEPENDS ${QUATVK_TEST_SPV})
add_dependencies(quatvk_tests quatvk_test_shaders)
target_include_directories(quatvk_tests PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
