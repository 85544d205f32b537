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
option(PHONGFIT_PYTHON "Build the Python module (python/) where pybind11 and Python's headers are found" ON)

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
# .npz samples: zlib inflates np.savez_compressed archives (src/npz_zip.h).
find_package(ZLIB REQUIRED)
# Images: OpenEXR for .exr, OpenCV for PNG / JPEG / TIFF (see cmake/FindOpenCVSplit.cmake).
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(OpenCVSplit REQUIRED)
# Meshes: assimp reads OBJ / PLY, Embree 3 casts the rays (image/mesh.h, image/ray_tracer.h).
find_package(assimp REQUIRED)
find_package(embree 3 REQUIRED)

# The library, in static libraries whose dependencies point one way:
#   phongfit_util ← phongfit_core ← phongfit_image
#                                 ← phongfit_fit ← phongfit_scene (fit_scene.h: also image)
#  - phongfit_util: threads and number formatting, on the standard library alone (internal);
#  - phongfit_core: the model, scenes, samples, synthesis, material files and export;
#  - phongfit_image: image scenes, image I/O, meshes and error maps, on OpenEXR, OpenCV, assimp
#    and Embree;
#  - phongfit_fit: the Ceres fit of samples held in memory;
#  - phongfit_scene: the fit of a scene file, from its samples or its images.
# Their public headers are include/phongfit/<module>/ (core, image, fit), included as
# "phongfit/fit/fit.h", and include only each other: neither Ceres nor Eigen nor OpenCV nor OpenEXR
# nor assimp nor Embree appears in them (tests/consumer checks each header on its own). The headers beside the sources
# in src/ and fit/ are internal: the command line, tests, benchmarks and fuzzers of this tree see
# them through phongfit_internal; an installed consumer never does.
include(GNUInstallDirs)
set(PHONGFIT_PUBLIC_INCLUDE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set(PHONGFIT_INTERNAL_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/fit)

add_library(phongfit_util src/util/format.cc)
target_include_directories(phongfit_util PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_util PUBLIC Threads::Threads)
target_compile_options(phongfit_util PRIVATE -Wall -Wextra)

add_library(phongfit_core
  src/export.cc
  src/file_util.cc
  src/image_spec.cc
  src/json_util.cc
  src/material_io.cc
  src/material_maps.cc
  src/model.cc
  src/npy_array.cc
  src/npz_zip.cc
  src/prediction_error.cc
  src/progress.cc
  src/samples.cc
  src/samples_csv.cc
  src/samples_npz.cc
  src/samples_npz_read.cc
  src/scene.cc
  src/shading.cc
  src/synth.cc)
target_include_directories(phongfit_core PUBLIC ${PHONGFIT_PUBLIC_INCLUDE}
  PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_core PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE phongfit_util ZLIB::ZLIB)
target_compile_options(phongfit_core PRIVATE -Wall -Wextra)

# Images: a consumer that fits samples it measured itself links none of this.
# OpenCV's codecs (PNG, JPEG, TIFF: imgcodecs and the ~120 shared libraries it needs) are a module
# loaded on first use (src/image_codecs.h), so that a run without such images starts in tens of
# milliseconds instead of ~0.2 s. It is built beside the tool and installed in lib/phongfit/.
add_library(phongfit_codecs MODULE src/image_codecs_module.cc)
target_include_directories(phongfit_codecs PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_codecs PRIVATE OpenCV::imgcodecs OpenCV::core)
target_compile_options(phongfit_codecs PRIVATE -Wall -Wextra)
set_target_properties(phongfit_codecs PROPERTIES PREFIX "lib"
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR} CXX_VISIBILITY_PRESET hidden)
install(TARGETS phongfit_codecs LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/phongfit)
add_library(phongfit_image
  src/colmap.cc
  src/opencv_calibration.cc
  src/diligent.cc
  src/error_map.cc
  src/image_codecs.cc
  src/image_header.cc
  src/image_io.cc
  src/image_render.cc
  src/image_scene.cc
  src/material_maps_io.cc
  src/mesh.cc
  src/ray_tracer.cc)
target_include_directories(phongfit_image PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_image PUBLIC phongfit_core
  PRIVATE phongfit_util OpenEXR::OpenEXR OpenEXR::OpenEXRCore OpenCV::imgproc OpenCV::core
  assimp::assimp embree ${CMAKE_DL_LIBS})
target_compile_definitions(phongfit_image PRIVATE
  PHONGFIT_CODECS_FILE_NAME="$<TARGET_FILE_NAME:phongfit_codecs>"
  PHONGFIT_CODECS_BUILD_PATH="$<TARGET_FILE:phongfit_codecs>"
  PHONGFIT_CODECS_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/phongfit/$<TARGET_FILE_NAME:phongfit_codecs>")
target_compile_options(phongfit_image PRIVATE -Wall -Wextra)
add_dependencies(phongfit_image phongfit_codecs)

# The fitting layer, on Ceres.
add_library(phongfit_fit
  fit/autodiff_fit.cc
  fit/estimate_uncertainty.cc
  fit/fit.cc
  fit/fit_data.cc
  fit/fit_options.cc
  fit/fit_report.cc
  fit/generic_fit.cc
  fit/identifiability.cc
  fit/initialize.cc
  fit/multi_start.cc
  fit/parameter_plan.cc
  fit/post_fit_checks.cc
  fit/sample_cost.cc
  fit/solve.cc
  fit/uncertainty_covariance.cc
  fit/uncertainty_curvature.cc
  fit/uncertainty_sums.cc
  fit/varying/lobe.cc
  fit/varying/maps.cc
  fit/varying/pixel_choice.cc
  fit/varying/pixel_data.cc
  fit/varying/pixel_index.cc
  fit/varying/projection.cc
  fit/varying/report.cc
  fit/varying/shared_errors.cc
  fit/varying/shared_solve.cc
  fit/varying/start.cc
  fit/varying/varying_fit.cc
  fit/varying/verdict.cc)
target_include_directories(phongfit_fit PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_fit PUBLIC phongfit_core PRIVATE phongfit_util Ceres::ceres)
target_compile_options(phongfit_fit PRIVATE -Wall -Wextra -fopenmp-simd)

add_library(phongfit_scene fit/fit_scene.cc)
target_include_directories(phongfit_scene PRIVATE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_scene PUBLIC phongfit_fit phongfit_image)
target_compile_options(phongfit_scene PRIVATE -Wall -Wextra)

# Everything, for a consumer that wants it all; each part alone as phongfit::core, ::image, ::fit,
# ::scene.
add_library(phongfit INTERFACE)
target_link_libraries(phongfit INTERFACE phongfit_core phongfit_image phongfit_fit phongfit_scene)
add_library(phongfit::phongfit ALIAS phongfit)
foreach(part IN ITEMS util core image fit scene)
  add_library(phongfit::${part} ALIAS phongfit_${part})
  set_target_properties(phongfit_${part} PROPERTIES EXPORT_NAME ${part}
    # The static libraries may end up in a consumer's shared library.
    POSITION_INDEPENDENT_CODE ON)
endforeach()

# The internal headers too, for the command line, tests, benchmarks and fuzzers of this tree.
add_library(phongfit_internal INTERFACE)
target_include_directories(phongfit_internal INTERFACE ${PHONGFIT_INTERNAL_INCLUDE})
target_link_libraries(phongfit_internal INTERFACE phongfit phongfit_util Ceres::ceres)

# The command line: its commands as a library (not installed) that the tests link too, and main.
add_library(phongfit_commands STATIC
  cli/check_command.cc
  cli/cli_flags.cc
  cli/commands.cc
  cli/export_command.cc
  cli/fit_batch.cc
  cli/compare_command.cc
  cli/fit_command.cc
  cli/fit_varying.cc
  cli/fit_output.cc
  cli/gallery_command.cc
  cli/import_command.cc
  cli/render_command.cc
  cli/render_images.cc
  cli/synth_command.cc)
target_include_directories(phongfit_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(phongfit_commands PUBLIC phongfit_internal CLI11::CLI11)
target_compile_definitions(phongfit_commands PRIVATE PHONGFIT_VERSION="${PROJECT_VERSION}")
target_compile_options(phongfit_commands PRIVATE -Wall -Wextra)
add_executable(phongfit_cli cli/main.cc)
set_target_properties(phongfit_cli PROPERTIES OUTPUT_NAME phongfit)
target_link_libraries(phongfit_cli PRIVATE phongfit_commands)
target_compile_definitions(phongfit_cli PRIVATE PHONGFIT_VERSION="${PROJECT_VERSION}")
target_compile_options(phongfit_cli PRIVATE -Wall -Wextra)

# Installation (cmake --install build --prefix P): the library as a CMake package, so that
# find_package(phongfit) gives phongfit::phongfit (or its parts); the public headers under
# include/phongfit/<module>/; the program. phongfit_util is installed as a library only: the
# static libraries need it at link time, no public header includes it.
include(CMakePackageConfigHelpers)
install(DIRECTORY include/phongfit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS phongfit_util phongfit_core phongfit_image phongfit_fit phongfit_scene phongfit
  EXPORT phongfitTargets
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
if(PHONGFIT_PYTHON)
  add_subdirectory(python)
endif()
if(PHONGFIT_FUZZ)
  add_subdirectory(fuzz)
endif()
if(PHONGFIT_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
