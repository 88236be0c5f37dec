# Benchmarks: one executable per bench/*.cpp, never part of ctest. Each prints a table and
# writes JSON (see bench/common.hpp). GLM and Eigen are the CPU baselines.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB QUATVK_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS QUATVK_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE quatvk Eigen3::Eigen)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/host/src ${CMAKE_CURRENT_SOURCE_DIR}
                             ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(${name} PRIVATE VK_NO_PROTOTYPES)
endforeach()
