cmake_minimum_required(VERSION 3.21)
project(hyperx VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 library for HyperX and VariBAD meta-reinforcement learning")

option(HYPERX_BUILD_TESTS "Build the unit tests (GoogleTest, run with CTest)" ${PROJECT_IS_TOP_LEVEL})
option(HYPERX_BUILD_EXAMPLES "Build the example trainers" ${PROJECT_IS_TOP_LEVEL})
option(HYPERX_BUILD_BENCHMARKS "Build the kernel benchmarks (Google Benchmark)" ${PROJECT_IS_TOP_LEVEL})
option(HYPERX_NATIVE "Compile all of the project's own executables with -march=native" OFF)
option(HYPERX_SANITIZE "Compile and link the project's own targets with ASan and UBSan (the sanitize preset)" OFF)
option(HYPERX_NATIVE_BENCHMARKS "Compile the benchmarks with -march=native (they run where built)" ON)
option(HYPERX_NATIVE_EXAMPLES "Compile the trainer (hyperx-train, hyperx-eval) with -march=native" ON)
# The agent templates compile slowly, and the sources of one test executable (or of the
# trainers' library) instantiate mostly the same ones: compiled as one translation unit
# (CMake's unity build) they take about half the CPU time of compiling them apart. Turn it off
# while editing one test file: a change then recompiles only that file.
option(HYPERX_UNITY_BUILD "Compile each test executable's and the trainers' sources as one translation unit" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# ---- MuJoCo (optional): the physics tasks Sparse HalfCheetahDir and Sparse AntGoal -----------
# Debian's libmujoco-dev ships a CMake package (mujoco::mujoco). The core headers never need it;
# without it every other target is built and tested, and this says once what was left out.
option(HYPERX_WITH_MUJOCO "Build the MuJoCo tasks, their tests and trainers (Debian: libmujoco-dev)" ON)
set(HYPERX_HAVE_MUJOCO OFF)
if(HYPERX_WITH_MUJOCO)
  find_package(mujoco 2.2 CONFIG QUIET)
  if(mujoco_FOUND)
    set(HYPERX_HAVE_MUJOCO ON)
    # Debian's mujocoConfig.cmake (2.2.2-3) lists /usr/include/libqhull_r/, which only exists
    # with libqhull-dev, and MuJoCo's public headers do not need: keep the directories that exist.
    get_target_property(_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
    set(_mujoco_existing)
    foreach(_dir IN LISTS _mujoco_includes)
      if(EXISTS "${_dir}")
        list(APPEND _mujoco_existing "${_dir}")
      endif()
    endforeach()
    set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mujoco_existing}")
    message(STATUS "hyperx: MuJoCo ${mujoco_VERSION} found: building sparse_cheetah_dir and sparse_ant_goal")
  else()
    message(STATUS "hyperx: MuJoCo not found (Debian: libmujoco-dev): leaving out sparse_cheetah_dir and sparse_ant_goal (tests, trainers, benchmarks)")
  endif()
else()
  message(STATUS "hyperx: HYPERX_WITH_MUJOCO is OFF: leaving out sparse_cheetah_dir and sparse_ant_goal (tests, trainers, benchmarks)")
endif()

# ---- MPI (optional): data-parallel training across processes (mpirun -np K hyperx-train) ------
# Debian's OpenMPI (libopenmpi-dev, openmpi-bin). Only the trainer links it; the core headers
# never include it (hyperx/mpi/communicator.hpp is the one header that does).
option(HYPERX_WITH_MPI "Build hyperx-train with MPI data-parallel training (Debian: libopenmpi-dev)" ON)
set(HYPERX_HAVE_MPI OFF)
if(HYPERX_WITH_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  if(MPI_CXX_FOUND AND MPIEXEC_EXECUTABLE)
    set(HYPERX_HAVE_MPI ON)
    message(STATUS "hyperx: MPI ${MPI_CXX_VERSION} found: hyperx-train runs under mpirun (${MPIEXEC_EXECUTABLE})")
  else()
    message(STATUS "hyperx: MPI not found (Debian: libopenmpi-dev openmpi-bin): hyperx-train runs in one process only")
  endif()
else()
  message(STATUS "hyperx: HYPERX_WITH_MPI is OFF: hyperx-train runs in one process only")
endif()

# ---- the library: headers only, Eigen is its one dependency -------------------------------
add_library(hyperx INTERFACE)
add_library(hyperx::hyperx ALIAS hyperx)
target_compile_features(hyperx INTERFACE cxx_std_20)
target_include_directories(hyperx INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hyperx INTERFACE Eigen3::Eigen)

# ---- hyperx::native (opt-in, exported): the machine's vector units for a program built where
# it runs. -march=native lets Eigen use AVX2/AVX-512 instead of SSE2 (the GEMMs run 2-4x faster);
# with GCC 12, whose AVX-512 intrinsics trip -W(maybe-)uninitialized inside Eigen (GCC bug
# 105593), those two warnings are off too.
add_library(hyperx_native INTERFACE)
add_library(hyperx::native ALIAS hyperx_native)
set_target_properties(hyperx_native PROPERTIES EXPORT_NAME native)
# -march=native brings FMA, and GCC's default -ffp-contract=fast then fuses a * b + c where it
# inlines: one function compiled into two translation units (a program and hyperx::agents) can
# round differently in the last bit, and an Actor would no longer reproduce the evaluation it
# deploys. Contraction off: every translation unit computes the same bits (the project's own
# targets get the same flag, hyperx_project_options below).
set(HYPERX_SAME_BITS_FLAGS $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
target_compile_options(hyperx_native INTERFACE ${HYPERX_SAME_BITS_FLAGS})
target_compile_options(hyperx_native INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-march=native>
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized;-Wno-uninitialized>)

# ---- hyperx::agents (exported): every method on the navigation tasks, compiled once ----------
# Programs that link it instantiate none of these agents again (include/hyperx/prebuilt_agents.hpp):
# a translation unit that trains one compiles in half the time. One translation unit for all of
# them: the methods and environments share most instantiations (the three environments' 18
# agents compile in half the CPU time of three units of six; docs/performance.md). Built for the
# machine it is built on when HYPERX_NATIVE_EXAMPLES is on (then it brings hyperx::native: the
# program must be built with the same vector flags as the library, or Eigen's alignment
# assumptions differ).
option(HYPERX_BUILD_AGENTS "Build the hyperx::agents library of compiled agents" ${PROJECT_IS_TOP_LEVEL})
if(HYPERX_BUILD_AGENTS)
  # hyperx_prebuilt_library(<target> <define> <what> <include> <lists...>): a static library of
  # one translation unit, prebuilt/<target>.cpp, that instantiates the lists (X-macros of
  # hyperx/prebuilt_agents.hpp) after `include`. Its users get `define`, which makes
  # hyperx/agent.hpp declare those instantiations instead of making them again.
  function(hyperx_prebuilt_library target define what include)
    set(HYPERX_PREBUILT_WHAT "${what}")
    set(HYPERX_PREBUILT_INCLUDE "${include}")
    list(JOIN ARGN "\n" HYPERX_PREBUILT_LISTS)
    set(source ${PROJECT_BINARY_DIR}/prebuilt/${target}.cpp)
    configure_file(${PROJECT_SOURCE_DIR}/src/prebuilt/agents.cpp.in ${source} @ONLY)
    add_library(${target} STATIC ${source})
    target_link_libraries(${target} PUBLIC hyperx)
    target_compile_definitions(${target} PUBLIC ${define})
    # The project's warnings, -O3 and (sanitize preset) sanitizers, which it does not export.
    target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:hyperx_project_options>)
    if(HYPERX_NATIVE_EXAMPLES)
      target_link_libraries(${target} PUBLIC hyperx_native)
    endif()
    # Built with the sanitizers (the sanitize preset), the library needs their runtime wherever
    # it is linked, an installed copy included.
    if(HYPERX_SANITIZE)
      target_link_options(${target} INTERFACE -fsanitize=address,undefined)
    endif()
  endfunction()
  hyperx_prebuilt_library(hyperx_agents HYPERX_PREBUILT_AGENTS "the three navigation tasks" ""
    "HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DEFINE_AGENT, TreasureMountain)"
    "HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DEFINE_AGENT, MultiStageGridWorld)"
    "HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DEFINE_AGENT, SparsePointRobot)")
  add_library(hyperx::agents ALIAS hyperx_agents)
  set_target_properties(hyperx_agents PROPERTIES EXPORT_NAME agents)
  # The MuJoCo tasks' agents, for the project's trainers, tests and benchmarks (not installed:
  # the package does not depend on MuJoCo).
  if(HYPERX_HAVE_MUJOCO)
    hyperx_prebuilt_library(hyperx_mujoco_agents HYPERX_PREBUILT_MUJOCO_AGENTS "the MuJoCo tasks"
      "#include <hyperx/env/mujoco.hpp>"
      "HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DEFINE_AGENT, SparseHalfCheetahDir)"
      "HYPERX_FOR_EACH_PREBUILT_ORACLE(HYPERX_DEFINE_AGENT, SparseHalfCheetahDir)"
      "HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DEFINE_AGENT, SparseAntGoal)")
    target_link_libraries(hyperx_mujoco_agents PUBLIC mujoco::mujoco)
  endif()
endif()

# ---- flags for the project's own targets (never exported) ---------------------------------
add_library(hyperx_project_options INTERFACE)
# Release: -O3, but -O2 for the tests (targets with the property HYPERX_TEST), whose own speed
# matters little and which compile a third faster (docs/performance.md, "Compile time").
# HYPERX_SAME_BITS_FLAGS as in hyperx::native: the same bits from every translation unit.
target_compile_options(hyperx_project_options INTERFACE ${HYPERX_SAME_BITS_FLAGS}
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Werror>
  $<$<AND:$<CXX_COMPILER_ID:GNU,Clang>,$<CONFIG:Release>>:$<IF:$<BOOL:$<TARGET_PROPERTY:HYPERX_TEST>>,-O2,-O3>>)
if(HYPERX_NATIVE)
  target_compile_options(hyperx_project_options INTERFACE -march=native)
endif()
# The sanitize preset: every test and trainer under AddressSanitizer and UndefinedBehaviorSanitizer,
# any report fatal (a test that trips one fails).
set(HYPERX_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer)
if(HYPERX_SANITIZE)
  target_compile_options(hyperx_project_options INTERFACE ${HYPERX_SANITIZER_FLAGS})
  target_link_options(hyperx_project_options INTERFACE -fsanitize=address,undefined)
endif()
# GCC 12's own AVX-512 intrinsics (_mm512_undefined_ps) trip -W(maybe-)uninitialized once
# inlined into Eigen's packet code (GCC bug 105593, fixed in 13): a false positive that
# -Werror would turn into a failed build wherever -march=native enables AVX-512.
if((HYPERX_NATIVE OR HYPERX_NATIVE_BENCHMARKS OR HYPERX_NATIVE_EXAMPLES) AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU"
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set(HYPERX_GCC12_AVX512_WORKAROUND -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
if(HYPERX_NATIVE AND HYPERX_GCC12_AVX512_WORKAROUND)
  target_compile_options(hyperx_project_options INTERFACE ${HYPERX_GCC12_AVX512_WORKAROUND})
endif()

# ---- install + package config ------------------------------------------------------------
install(TARGETS hyperx hyperx_native EXPORT hyperxTargets)
if(HYPERX_BUILD_AGENTS)
  install(TARGETS hyperx_agents EXPORT hyperxTargets)
endif()
install(DIRECTORY include/hyperx DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT hyperxTargets NAMESPACE hyperx:: DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/hyperx)
configure_package_config_file(cmake/hyperxConfig.cmake.in
  ${PROJECT_BINARY_DIR}/hyperxConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/hyperx)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hyperxConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/hyperxConfig.cmake ${PROJECT_BINARY_DIR}/hyperxConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/hyperx)

if(HYPERX_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HYPERX_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(HYPERX_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# ---- Python (optional): the module `hyperx` (python/), built on the trainers' agents ---------
# Debian's pybind11-dev, python3-dev and python3-numpy. Without them everything else is built
# and tested, and this says once what was left out.
option(HYPERX_WITH_PYTHON "Build the Python module hyperx (Debian: pybind11-dev python3-dev python3-numpy)" ON)
if(HYPERX_WITH_PYTHON AND NOT HYPERX_BUILD_EXAMPLES)
  message(STATUS "hyperx: HYPERX_BUILD_EXAMPLES is OFF: leaving out the Python module (it is built on the trainers' agents)")
elseif(HYPERX_WITH_PYTHON AND HYPERX_SANITIZE)
  # An ASan-instrumented module only loads into an interpreter started with libasan preloaded.
  message(STATUS "hyperx: HYPERX_SANITIZE is ON: leaving out the Python module (it would need python3 run with libasan preloaded)")
elseif(HYPERX_WITH_PYTHON)
  add_subdirectory(python)
else()
  message(STATUS "hyperx: HYPERX_WITH_PYTHON is OFF: leaving out the Python module")
endif()
