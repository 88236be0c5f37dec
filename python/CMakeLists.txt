# The Python module `quatvk` (pybind11): a package in ${CMAKE_BINARY_DIR}/python/quatvk holding the
# compiled extension _quatvk and the pure-Python files of python/quatvk/. Importable with
# PYTHONPATH=${CMAKE_BINARY_DIR}/python; `cmake --install` puts it into the prefix's site-packages.
#
# Python is Debian's /usr/bin/python3 unless Python_EXECUTABLE (or PYTHON_EXECUTABLE) is given: the
# module needs numpy in the interpreter it is built for.
if(NOT DEFINED Python_EXECUTABLE)
  if(DEFINED PYTHON_EXECUTABLE)
    set(Python_EXECUTABLE ${PYTHON_EXECUTABLE})
  elseif(EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module NumPy QUIET)
set(PYBIND11_FINDPYTHON ON)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()

set(_quatvk_python_default OFF)
if(Python_FOUND AND Python_NumPy_FOUND AND pybind11_FOUND AND NOT QUATVK_SANITIZE)
  set(_quatvk_python_default ON)   # a sanitized module could not be imported by a plain interpreter
endif()
option(QUATVK_BUILD_PYTHON "Build the Python module quatvk (pybind11, numpy)" ${_quatvk_python_default})
if(QUATVK_BUILD_PYTHON AND QUATVK_SANITIZE)
  message(STATUS "quatvk: Python module not built with QUATVK_SANITIZE (a plain interpreter cannot load an ASan module)")
  return()
endif()
if(NOT QUATVK_BUILD_PYTHON)
  if(NOT _quatvk_python_default)
    message(STATUS "quatvk: Python module not built (needs python3-dev, python3-numpy, pybind11-dev; off with QUATVK_SANITIZE)")
  endif()
  return()
endif()
if(NOT (Python_FOUND AND Python_NumPy_FOUND AND pybind11_FOUND))
  message(FATAL_ERROR "QUATVK_BUILD_PYTHON=ON needs Python 3 with numpy (python3-dev, python3-numpy) and pybind11 (pybind11-dev); "
                      "Python_EXECUTABLE=${Python_EXECUTABLE}")
endif()
message(STATUS "quatvk: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(QUATVK_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "")
set(QUATVK_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "")

file(GLOB QUATVK_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(quatvk_python MODULE ${QUATVK_PY_SOURCES})
# common/parallel.hpp (header-only): the library's parallel for, used by the value checks
# catalog/catalog.hpp (header-only): the element-wise operations, with shaders/ops.h from the source root
target_include_directories(quatvk_python PRIVATE ${CMAKE_SOURCE_DIR}/host/src ${CMAKE_SOURCE_DIR})
target_link_libraries(quatvk_python PRIVATE quatvk)
target_compile_options(quatvk_python PRIVATE ${QUATVK_WARNINGS})
set_target_properties(quatvk_python PROPERTIES OUTPUT_NAME _quatvk
  LIBRARY_OUTPUT_DIRECTORY ${QUATVK_PYTHON_DIR}/quatvk)

# The pure-Python part, copied next to the extension at build time; __init__.py already when
# configuring (and again whenever it changes), so that a tree not built yet is never imported as an
# empty namespace package: its import names the missing extension and how to build it.
file(GLOB QUATVK_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/quatvk/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/quatvk/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/quatvk/py.typed)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/quatvk/__init__.py ${QUATVK_PYTHON_DIR}/quatvk/__init__.py COPYONLY)
set(_quatvk_py_out)
foreach(f ${QUATVK_PY_FILES})
  get_filename_component(name ${f} NAME)
  if(name STREQUAL "__init__.py")
    continue()
  endif()
  add_custom_command(OUTPUT ${QUATVK_PYTHON_DIR}/quatvk/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${QUATVK_PYTHON_DIR}/quatvk/${name}
    DEPENDS ${f} VERBATIM)
  list(APPEND _quatvk_py_out ${QUATVK_PYTHON_DIR}/quatvk/${name})
endforeach()
add_custom_target(quatvk_python_files ALL DEPENDS ${_quatvk_py_out})
add_dependencies(quatvk_python quatvk_python_files)

set(QUATVK_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages"
    CACHE STRING "Where cmake --install puts the Python package quatvk (relative to the prefix)")
install(TARGETS quatvk_python LIBRARY DESTINATION ${QUATVK_PYTHON_INSTALL_DIR}/quatvk)
install(FILES ${QUATVK_PY_FILES} DESTINATION ${QUATVK_PYTHON_INSTALL_DIR}/quatvk)

if(QUATVK_BUILD_TESTS)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/python ${CMAKE_BINARY_DIR}/tests/python)
endif()
