# The Python module `hyperx`: bindings only; the agents come compiled from hyperx_trainers, so
# that library and the prebuilt agents (hyperx::agents, hyperx_mujoco_agents) are built as position-independent code for the shared module.
#
# Debian's interpreter is preferred (/usr/bin/python3, where python3-numpy installs numpy) over
# another python3 earlier on PATH; -DPython_EXECUTABLE=... chooses one.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module NumPy QUIET)
if(Python_FOUND AND Python_NumPy_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT Python_NumPy_FOUND)
  message(STATUS "hyperx: no Python 3 with its headers and numpy (Debian: python3-dev python3-numpy): leaving out the Python module")
  return()
endif()
if(NOT pybind11_FOUND)
  message(STATUS "hyperx: pybind11 not found (Debian: pybind11-dev): leaving out the Python module")
  return()
endif()
message(STATUS "hyperx: Python ${Python_VERSION} and pybind11 ${pybind11_VERSION} found: building the Python module hyperx")

set_target_properties(hyperx_trainers PROPERTIES POSITION_INDEPENDENT_CODE ON)
foreach(_agents hyperx_agents hyperx_mujoco_agents)
  if(TARGET ${_agents})
    set_target_properties(${_agents} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()

# NO_EXTRAS: no link-time optimisation of the trainers' large objects, no stripping.
pybind11_add_module(hyperx_python MODULE NO_EXTRAS hyperx_module.cpp)
set_target_properties(hyperx_python PROPERTIES OUTPUT_NAME hyperx)
target_link_libraries(hyperx_python PRIVATE hyperx_trainers hyperx_project_options)
if(HYPERX_NATIVE_EXAMPLES)
  # The vector flags of the library it links (Eigen's alignment follows them).
  target_link_libraries(hyperx_python PRIVATE hyperx_native)
endif()

if(HYPERX_BUILD_TESTS)
  add_test(NAME python_module
    COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/test_module.py
      ${CMAKE_CURRENT_BINARY_DIR}/test_scratch $<TARGET_FILE:hyperx-train>)
  set_tests_properties(python_module PROPERTIES LABELS "python" TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:hyperx_python>")
endif()
