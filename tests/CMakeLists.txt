find_package(GTest REQUIRED)
include(GoogleTest)

# One test program per source file, named after it.
function(phongfit_test name)
  add_executable(${name} ${name}.cc ${ARGN})
  target_link_libraries(${name} PRIVATE phongfit_internal GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    PHONGFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PHONGFIT_BINARY="$<TARGET_FILE:phongfit_cli>")
  # Each program's temporary files in its own folder of this build tree: the tests name their
  # folders (phongfit_<test>_<case>), so two checkouts, or two build types of one, testing at
  # once would otherwise share (and remove) each other's under /tmp.
  set(tmp "${CMAKE_CURRENT_BINARY_DIR}/tmp/${name}")
  file(MAKE_DIRECTORY "${tmp}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "TMPDIR=${tmp}")
endfunction()

phongfit_test(model_test)
phongfit_test(phong_kernel_test)
phongfit_test(normalized_blinn_phong_test)
add_dependencies(normalized_blinn_phong_test phongfit_cli)
phongfit_test(generic_fit_test)
phongfit_test(samples_test)
phongfit_test(samples_npz_test)
target_link_libraries(samples_npz_test PRIVATE ZLIB::ZLIB)
add_dependencies(samples_npz_test phongfit_cli)
phongfit_test(scene_test)
phongfit_test(synth_test)
phongfit_test(fit_test)
phongfit_test(initialize_test)
phongfit_test(sample_cost_test)
phongfit_test(centred_gauge_test)
phongfit_test(random_scenes_test)
phongfit_test(golden_fits_test)
# The recording's bits are those of one compiler configuration: the kernels' `omp simd`
# reductions may be ordered differently at another optimisation level (measured: every fit of the
# sanitizer build, RelWithDebInfo, differs from Release in the last bits).
set(PHONGFIT_GOLDEN_BUILD "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE}")
if(PHONGFIT_SANITIZE)
  string(APPEND PHONGFIT_GOLDEN_BUILD " sanitize")
endif()
target_compile_definitions(golden_fits_test PRIVATE PHONGFIT_GOLDEN_BUILD="${PHONGFIT_GOLDEN_BUILD}")
phongfit_test(golden_varying_fits_test)
target_compile_definitions(golden_varying_fits_test PRIVATE
  PHONGFIT_GOLDEN_BUILD="${PHONGFIT_GOLDEN_BUILD}")
phongfit_test(cli_test)
add_dependencies(cli_test phongfit_cli)
phongfit_test(cli_flags_test)
target_link_libraries(cli_flags_test PRIVATE phongfit_commands)
phongfit_test(render_images_test)
target_link_libraries(render_images_test PRIVATE phongfit_commands)
phongfit_test(fit_scene_test)
phongfit_test(fit_data_test)
phongfit_test(colmap_test)
add_dependencies(colmap_test phongfit_cli)
phongfit_test(opencv_calibration_test)
add_dependencies(opencv_calibration_test phongfit_cli)
# phongfit links no calib3d; where it is installed (libopencv-calib3d-dev), the test also holds the
# importer's Rodrigues and projection against cv::Rodrigues and cv::projectPoints live, beside the
# values tests/data/opencv/make_data.cc recorded from them.
find_library(PHONGFIT_OPENCV_CALIB3D_LIBRARY opencv_calib3d)
find_path(PHONGFIT_OPENCV_CALIB3D_INCLUDE opencv2/calib3d.hpp PATH_SUFFIXES opencv4)
mark_as_advanced(PHONGFIT_OPENCV_CALIB3D_LIBRARY PHONGFIT_OPENCV_CALIB3D_INCLUDE)
if(PHONGFIT_OPENCV_CALIB3D_LIBRARY AND PHONGFIT_OPENCV_CALIB3D_INCLUDE)
  target_include_directories(opencv_calibration_test PRIVATE ${PHONGFIT_OPENCV_CALIB3D_INCLUDE})
  target_link_libraries(opencv_calibration_test PRIVATE ${PHONGFIT_OPENCV_CALIB3D_LIBRARY}
    OpenCV::core)
  target_compile_definitions(opencv_calibration_test PRIVATE PHONGFIT_HAVE_CALIB3D=1)
endif()
phongfit_test(util_test)

phongfit_test(export_test)
phongfit_test(export_command_test)
phongfit_test(fit_batch_test)
add_dependencies(export_command_test phongfit_cli)
add_dependencies(fit_batch_test phongfit_cli)

# The installed package works for a project outside this one: install into a fresh prefix, then
# build and run tests/consumer against it.
set(PHONGFIT_CONSUMER_FLAGS "")
if(PHONGFIT_SANITIZE)
  set(PHONGFIT_CONSUMER_FLAGS "-fsanitize=address,undefined")
endif()
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCXX_FLAGS=${PHONGFIT_CONSUMER_FLAGS}
    -DLINKER_FLAGS=${PHONGFIT_CONSUMER_FLAGS}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
phongfit_test(image_io_test)
phongfit_test(image_header_test)
target_link_libraries(image_header_test PRIVATE OpenEXR::OpenEXR)  # writes bare headers
target_link_libraries(image_io_test PRIVATE OpenCV::imgcodecs)  # writes BGR files directly
phongfit_test(image_spec_test)
phongfit_test(image_scene_test)
target_link_libraries(image_scene_test PRIVATE OpenEXR::OpenEXR)  # writes NaN pixels directly
phongfit_test(image_render_test)
phongfit_test(prediction_error_test)
phongfit_test(error_map_test)
phongfit_test(diligent_test)
phongfit_test(image_commands_test)
target_link_libraries(image_commands_test PRIVATE OpenEXR::OpenEXR)  # image_bombs.h
add_dependencies(image_commands_test phongfit_cli)
phongfit_test(bad_input_test)
add_dependencies(bad_input_test phongfit_cli)
phongfit_test(file_util_test)
# Through the binary: file_util's input guard as every command meets it.
phongfit_test(overwrite_input_test)
phongfit_test(disk_full_test)
add_dependencies(disk_full_test phongfit_cli)
add_dependencies(overwrite_input_test phongfit_cli)
phongfit_test(json_util_test)
phongfit_test(progress_test)
add_dependencies(progress_test phongfit_cli)
phongfit_test(fuzz_regression_test ${PROJECT_SOURCE_DIR}/fuzz/fuzz_targets.cc)
target_include_directories(fuzz_regression_test PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
phongfit_test(identifiability_test)
phongfit_test(parameter_plan_test)
phongfit_test(uncertainty_test)
phongfit_test(stress_test)
phongfit_test(gallery_command_test)
add_dependencies(gallery_command_test phongfit_cli)
phongfit_test(image_errors_test)
add_dependencies(image_errors_test phongfit_cli)
phongfit_test(varying_fit_test)
phongfit_test(varying_cli_test)
add_dependencies(varying_cli_test phongfit_cli)
phongfit_test(varying_real_data_test)
phongfit_test(varying_random_scenes_test)
phongfit_test(varying_scene_property_test)
phongfit_test(mesh_test)
phongfit_test(ray_tracer_test)
phongfit_test(mesh_scene_test)
add_dependencies(mesh_scene_test phongfit_cli)
phongfit_test(texel_maps_test)
add_dependencies(texel_maps_test phongfit_cli)
