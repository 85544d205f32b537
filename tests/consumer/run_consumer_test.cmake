# Installs the build into a fresh prefix, then configures, builds and runs tests/consumer against
# that prefix only. Run with cmake -P and -DBUILD_DIR, -DSOURCE_DIR (tests/consumer), -DWORK_DIR,
# -DGENERATOR, -DCXX_COMPILER, -DCXX_FLAGS, -DLINKER_FLAGS.
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
# The public headers stand alone: each compiles on its own (one source that includes only it),
# and none includes a dependency the package keeps private or a header it does not install.
file(GLOB_RECURSE headers RELATIVE ${prefix}/include ${prefix}/include/phongfit/*.h)
if(NOT headers)
  message(FATAL_ERROR "no headers installed under ${prefix}/include/phongfit")
endif()
set(header_sources "")
foreach(header IN LISTS headers)
  file(STRINGS ${prefix}/include/${header} includes REGEX "^[ \t]*#[ \t]*include")
  foreach(line IN LISTS includes)
    if(line MATCHES "ceres|opencv|Imf|OpenEXR|Eigen|assimp|embree" OR
       (line MATCHES "\"" AND NOT line MATCHES "\"phongfit/"))
      message(FATAL_ERROR "${header} includes what a consumer cannot see: ${line}")
    endif()
  endforeach()
  string(MAKE_C_IDENTIFIER ${header} stem)
  file(WRITE ${WORK_DIR}/headers/${stem}.cc "#include <${header}>\n")
  list(APPEND header_sources ${WORK_DIR}/headers/${stem}.cc)
endforeach()
list(LENGTH headers header_count)
message(STATUS "${header_count} public headers")
run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    "-DPHONGFIT_HEADER_SOURCES=${header_sources}"
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
    "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}")
# The package must come from the fresh prefix, not from anywhere else on the machine.
file(STRINGS ${WORK_DIR}/build/CMakeCache.txt found REGEX "^phongfit_DIR:")
if(NOT found MATCHES "${prefix}/")
  message(FATAL_ERROR "phongfit was not found in ${prefix}: ${found}")
endif()
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer)
message(STATUS "${run_output}")
if(NOT run_output MATCHES "\nrecovered\n")
  message(FATAL_ERROR "the consumer did not recover the material")
endif()
