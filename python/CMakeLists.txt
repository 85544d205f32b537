# The Python module: build/python/phongfit/ (__init__.py and the extension _phongfit), importable
# with PYTHONPATH=build/python, installed by `cmake --install` into the Python's path under the
# install prefix (PHONGFIT_PYTHON_INSTALL_DIR).
#
# The Python is /usr/bin/python3 where it exists, whatever `python3` is first on PATH (a pyenv or
# a virtualenv): Debian's python3-numpy, python3-pytest and pybind11-dev belong to it. Another
# Python: -DPython3_EXECUTABLE=/path/to/python3 (with its NumPy, pytest and pybind11).
if(PHONGFIT_SANITIZE OR PHONGFIT_FUZZ)
  # A sanitized extension cannot load into an unsanitized interpreter (the runtime must come
  # first), and LeakSanitizer would report CPython's own allocations.
  message(STATUS "phongfit: the Python module is not built with the sanitizers")
  return()
endif()
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  set(PYBIND11_FINDPYTHON ON)  # pybind11 takes the Python found above
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "phongfit: the Python module is not built (needs Python 3 with its headers and "
                 "pybind11: Debian's python3-dev and pybind11-dev)")
  return()
endif()
message(STATUS "phongfit: the Python module is built for ${Python3_EXECUTABLE} "
               "(${Python3_VERSION})")

set(PHONGFIT_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/phongfit)
# NO_EXTRAS: no link-time optimisation (the library's objects are not compiled for it, and its
# code must be the command line's, bit for bit) and no stripping.
pybind11_add_module(phongfit_python MODULE NO_EXTRAS src/module.cc)
set_target_properties(phongfit_python PROPERTIES OUTPUT_NAME _phongfit
  LIBRARY_OUTPUT_DIRECTORY ${PHONGFIT_PYTHON_PACKAGE_DIR})
target_link_libraries(phongfit_python PRIVATE phongfit_scene)
target_compile_options(phongfit_python PRIVATE -Wall -Wextra)
# The package's Python files beside the extension, copied again whenever they change.
configure_file(phongfit/__init__.py ${PHONGFIT_PYTHON_PACKAGE_DIR}/__init__.py COPYONLY)

# Where the package lands under the install prefix: Debian's Python reads
# <prefix>/lib/python3.X/dist-packages for the prefix /usr/local (the default), others
# site-packages.
if(Python3_SITEARCH MATCHES "dist-packages")
  set(phongfit_site dist-packages)
else()
  set(phongfit_site site-packages)
endif()
set(PHONGFIT_PYTHON_INSTALL_DIR
  lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${phongfit_site}
  CACHE STRING "Where the Python package is installed, relative to the install prefix")
install(TARGETS phongfit_python LIBRARY DESTINATION ${PHONGFIT_PYTHON_INSTALL_DIR}/phongfit)
install(FILES phongfit/__init__.py DESTINATION ${PHONGFIT_PYTHON_INSTALL_DIR}/phongfit)

if(PHONGFIT_BUILD_TESTS)
  # The pytest suite (python/tests) against the built package and the built program.
  add_test(NAME python_tests
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python;PHONGFIT_BINARY=$<TARGET_FILE:phongfit_cli>;PHONGFIT_BUILD_DIR=${PROJECT_BINARY_DIR}"
    TIMEOUT 600)
endif()
