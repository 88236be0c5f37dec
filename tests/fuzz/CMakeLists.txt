# libFuzzer targets (configure with CXX=clang++ and -DQUATVK_FUZZ=ON; scripts/fuzz.sh does it):
#   fuzz_csv   the CSV reader (parseCsv), fuzz_npy   the .npy reader (header and body, parseNpy),
#   fuzz_args  the command-line option parser (Args, helpText).
# Each is built with ASan + UBSan (UBSan reports abort the run); seeds in corpus/<target>/,
# inputs that once crashed (kept as regression inputs) in regressions/<target>/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "QUATVK_FUZZ needs clang: configure with CC=clang CXX=clang++ (scripts/fuzz.sh)")
endif()
set(QUATVK_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
file(GLOB QUATVK_FUZZ_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/cli/io/*.cpp)
add_library(quatvk_fuzz_cli STATIC ${QUATVK_FUZZ_IO_SOURCES} ${CMAKE_SOURCE_DIR}/host/cli/args.cpp)
target_include_directories(quatvk_fuzz_cli PUBLIC ${CMAKE_SOURCE_DIR}/host/cli ${CMAKE_SOURCE_DIR}/host/include)
target_compile_options(quatvk_fuzz_cli PUBLIC ${QUATVK_FUZZ_FLAGS})
foreach(t csv npy args)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE quatvk_fuzz_cli)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endforeach()
