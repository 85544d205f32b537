cmake_minimum_required(VERSION 3.25)
project(phongfit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PHONGFIT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PHONGFIT_BUILD_BENCHMARKS "Build the benchmarks under bench/" ON)
option(PHONGFIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(PHONGFIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
option(PHONGFIT_FUZZ "Build the libFuzzer programs under fuzz/ (needs clang)" OFF)
if(PHONGFIT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Ceres 2.1 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
# Images: OpenEXR for .exr, OpenCV for PNG / JPEG / TIFF (see cmake/FindOpenCVSplit.cmake).
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(OpenCVSplit REQUIRED)

# Below everything: threads and number formatting, on the standard library alone.
add_library(phongfit_util src/util/format.cc)
target_include_directories(phongfit_util PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:include/phongfit>)
target_link_libraries(phongfit_util PUBLIC Threads::Threads)
target_compile_options(phongfit_util PRIVATE -Wall -Wextra)

# The library: model, samples, I/O. Knows nothing of Ceres or the command line.
add_library(phongfit_core
  src/export.cc
  src/diligent.cc
  src/error_map.cc
  src/file_util.cc
  src/image_io.cc
  src/image_render.cc
  src/image_scene.cc
  src/image_spec.cc
  src/json_util.cc
  src/material_io.cc
  src/model.cc
  src/prediction_error.cc
  src/progress.cc
  src/samples.cc
  src/scene.cc
  src/shading.cc
  src/synth.cc)
target_include_directories(phongfit_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:include/phongfit>)
target_link_libraries(phongfit_core PUBLIC phongfit_util glm::glm nlohmann_json::nlohmann_json)
# Image codecs stay behind src/image_io.h: nothing public includes their headers.
target_link_libraries(phongfit_core PRIVATE OpenEXR::OpenEXR OpenCV::imgcodecs OpenCV::imgproc
  OpenCV::core Threads::Threads)
target_compile_options(phongfit_core PRIVATE -Wall -Wextra)

# The fitting layer, on Ceres.
add_library(phongfit_fit
  fit/autodiff_fit.cc
  fit/fit.cc
  fit/fit_data.cc
  fit/fit_options.cc
  fit/fit_report.cc
  fit/fit_scene.cc
  fit/generic_fit.cc
  fit/identifiability.cc
  fit/initialize.cc
  fit/multi_start.cc
  fit/parameter_plan.cc
  fit/post_fit_checks.cc
  fit/sample_cost.cc
  fit/solve.cc
  fit/estimate_uncertainty.cc)
target_include_directories(phongfit_fit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/fit>
  $<INSTALL_INTERFACE:include/phongfit>)
target_link_libraries(phongfit_fit PUBLIC phongfit_core Ceres::ceres Threads::Threads)
target_compile_options(phongfit_fit PRIVATE -Wall -Wextra -fopenmp-simd)

add_library(phongfit INTERFACE)
target_link_libraries(phongfit INTERFACE phongfit_core phongfit_fit)
add_library(phongfit::phongfit ALIAS phongfit)

# The command line: its commands as a library (not installed) that the tests link too, and main.
add_library(phongfit_commands STATIC
  cli/check_command.cc
  cli/cli_flags.cc
  cli/commands.cc
  cli/export_command.cc
  cli/fit_batch.cc
  cli/compare_command.cc
  cli/fit_command.cc
  cli/fit_output.cc
  cli/gallery_command.cc
  cli/import_command.cc
  cli/render_command.cc
  cli/render_images.cc
  cli/synth_command.cc)
target_include_directories(phongfit_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(phongfit_commands PUBLIC phongfit::phongfit CLI11::CLI11)
target_compile_definitions(phongfit_commands PRIVATE PHONGFIT_VERSION="${PROJECT_VERSION}")
target_compile_options(phongfit_commands PRIVATE -Wall -Wextra)
add_executable(phongfit_cli cli/main.cc)
set_target_properties(phongfit_cli PROPERTIES OUTPUT_NAME phongfit)
target_link_libraries(phongfit_cli PRIVATE phongfit_commands)
target_compile_definitions(phongfit_cli PRIVATE PHONGFIT_VERSION="${PROJECT_VERSION}")
target_compile_options(phongfit_cli PRIVATE -Wall -Wextra)

# Installation (cmake --install build --prefix P): the library as a CMake package, so that
# find_package(phongfit) gives phongfit::phongfit; the headers flat in include/phongfit, since they
# include each other by bare name (include/ is on the path too, for <phongfit/fit.h>); the program.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
target_include_directories(phongfit INTERFACE $<INSTALL_INTERFACE:include>)
# The static libraries may end up in a consumer's shared library.
set_target_properties(phongfit_util phongfit_core phongfit_fit PROPERTIES
  POSITION_INDEPENDENT_CODE ON)
file(GLOB PHONGFIT_PUBLIC_HEADERS CONFIGURE_DEPENDS src/*.h fit/*.h)
install(FILES ${PHONGFIT_PUBLIC_HEADERS} DESTINATION include/phongfit)
# Included as "util/x.h" (see phongfit_util's include directories).
file(GLOB PHONGFIT_UTIL_HEADERS CONFIGURE_DEPENDS src/util/*.h)
install(FILES ${PHONGFIT_UTIL_HEADERS} DESTINATION include/phongfit/util)
install(TARGETS phongfit_util phongfit_core phongfit_fit phongfit EXPORT phongfitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS phongfit_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(PHONGFIT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/phongfit)
install(EXPORT phongfitTargets NAMESPACE phongfit:: DESTINATION ${PHONGFIT_CMAKE_DIR})
configure_package_config_file(cmake/phongfitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/phongfitConfig.cmake INSTALL_DESTINATION ${PHONGFIT_CMAKE_DIR})
# 0.x: a minor version may break the API.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/phongfitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/phongfitConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/phongfitConfigVersion.cmake
  cmake/FindOpenCVSplit.cmake DESTINATION ${PHONGFIT_CMAKE_DIR})

if(PHONGFIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PHONGFIT_FUZZ)
  add_subdirectory(fuzz)
endif()
if(PHONGFIT_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
