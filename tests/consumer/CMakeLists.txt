# A project outside phongfit that uses its installed package, as a user's would: the test
# install_consumer (tests/CMakeLists.txt) builds and runs it against a fresh install.
cmake_minimum_required(VERSION 3.25)
project(phongfit_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(phongfit 0.1 REQUIRED)

# The fit alone (phongfit::fit brings phongfit::core): a consumer that fits samples it measured
# itself needs neither the image codecs nor the umbrella target.
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE phongfit::fit)

# Each public header on its own (run_consumer_test.cmake writes one source per header).
if(PHONGFIT_HEADER_SOURCES)
  add_library(public_headers OBJECT ${PHONGFIT_HEADER_SOURCES})
  target_link_libraries(public_headers PRIVATE phongfit::phongfit)
endif()
