# The Python tests (pytest), one CTest test per file, with the module from ${QUATVK_PYTHON_DIR}.
# Exit code 77 = no Vulkan device (conftest.py): CTest reports the test as skipped, never as passed.
# QUATVK_VALIDATION=1 as for the C++ tests: any validation message fails the test (conftest.py).
file(GLOB QUATVK_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(t ${QUATVK_PY_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME python:${name}
    COMMAND ${QUATVK_PYTHON_EXECUTABLE} -m pytest ${t} -q -p no:cacheprovider
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python:${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${QUATVK_PYTHON_DIR};QUATVK_VALIDATION=1;PYTHONDONTWRITEBYTECODE=1;QUATVK_BINARY_DIR=${CMAKE_BINARY_DIR}")
endforeach()
# The GPU-heavy files once more with synchronization validation (as the C++ [gpu] tests).
foreach(name test_functions test_threads test_tracks)
  add_test(NAME python-syncval:${name}
    COMMAND ${QUATVK_PYTHON_EXECUTABLE} -m pytest ${CMAKE_CURRENT_SOURCE_DIR}/${name}.py -q -p no:cacheprovider
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python-syncval:${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${QUATVK_PYTHON_DIR};QUATVK_VALIDATION=1;QUATVK_SYNC_VALIDATION=1;PYTHONDONTWRITEBYTECODE=1")
endforeach()
# scipy's own tests of Rotation, Slerp and RotationSpline (from Debian's python3-scipy), unmodified,
# against quatvk's classes: on the default device and on the CPU reference (scipy_referee/referee.py).
foreach(device default cpu)
  set(env "PYTHONPATH=${QUATVK_PYTHON_DIR};QUATVK_VALIDATION=1;PYTHONDONTWRITEBYTECODE=1")
  if(device STREQUAL "cpu")
    set(env "${env};QUATVK_DEVICE=cpu")
  endif()
  add_test(NAME python:scipy_referee_${device}
    COMMAND ${QUATVK_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scipy_referee/run.py
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scipy_referee)
  set_tests_properties(python:scipy_referee_${device} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "${env}")
endforeach()
# `pip install <source>` into a venv, import, `pip uninstall` (pip_roundtrip.py): builds the module
# once more from a copy of the tree, in a temporary folder (with ccache where installed).
add_test(NAME python:pip_install COMMAND ${QUATVK_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/pip_roundtrip.py ${PROJECT_SOURCE_DIR})
set_tests_properties(python:pip_install PROPERTIES TIMEOUT 1500 PROCESSORS 2 ENVIRONMENT "QUATVK_VALIDATION=1")
