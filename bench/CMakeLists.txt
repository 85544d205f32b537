find_package(benchmark REQUIRED)

add_executable(fit_bench fit_bench.cc)
target_link_libraries(fit_bench PRIVATE phongfit_internal CLI11::CLI11)

add_executable(model_bench model_bench.cc)
target_link_libraries(model_bench PRIVATE phongfit_internal benchmark::benchmark benchmark::benchmark_main)

add_executable(accumulate_bench accumulate_bench.cc)
target_link_libraries(accumulate_bench PRIVATE phongfit_internal benchmark::benchmark benchmark::benchmark_main)

add_executable(crb_bench crb_bench.cc)
target_link_libraries(crb_bench PRIVATE phongfit_internal CLI11::CLI11)

add_executable(varying_bench varying_bench.cc)
target_link_libraries(varying_bench PRIVATE phongfit_internal CLI11::CLI11)

add_executable(raycast_bench raycast_bench.cc)
target_link_libraries(raycast_bench PRIVATE phongfit_internal CLI11::CLI11)
add_executable(camera_bench camera_bench.cc)
target_link_libraries(camera_bench PRIVATE phongfit_internal benchmark::benchmark benchmark::benchmark_main)

add_executable(convergence_bench convergence_bench.cc)
target_link_libraries(convergence_bench PRIVATE phongfit_internal CLI11::CLI11)

add_executable(read_bench read_bench.cc)
target_link_libraries(read_bench PRIVATE phongfit_internal CLI11::CLI11)

add_executable(prefault_bench prefault_bench.cc)
target_link_libraries(prefault_bench PRIVATE phongfit_internal CLI11::CLI11)
