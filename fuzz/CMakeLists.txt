# libFuzzer programs, one per parser (PHONGFIT_FUZZ=ON, clang only; see .ci/fuzz). Everything in
# the build is compiled with -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PHONGFIT_FUZZ needs clang: configure with CXX=clang++")
endif()

add_library(phongfit_fuzz_targets STATIC fuzz_targets.cc)
target_include_directories(phongfit_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(phongfit_fuzz_targets PUBLIC phongfit_core phongfit_util)
target_include_directories(phongfit_fuzz_targets PUBLIC ${PHONGFIT_INTERNAL_INCLUDE})

foreach(parser scene_json samples_csv samples_npz material_json)
  add_executable(${parser}_fuzzer ${parser}_fuzzer.cc)
  target_link_libraries(${parser}_fuzzer PRIVATE phongfit_fuzz_targets)
  target_link_options(${parser}_fuzzer PRIVATE -fsanitize=fuzzer)
endforeach()
