# hyperx-train, hyperx-eval and hyperx-results end to end: kill and resume, bad input, --list,
# the results tables. Added by
# examples/CMakeLists.txt, which defines the programs (tests/ is configured before examples/).
find_program(HYPERX_BASH bash)
if(NOT HYPERX_BASH)
  message(STATUS "bash not found: the hyperx-train/hyperx-eval tests are skipped")
  return()
endif()

# cli_tests.sh <hyperx-train> <hyperx-eval> <scratch dir> <case> <hyperx-results> [mpirun]
function(hyperx_cli_test name case)
  add_test(NAME ${name}
    COMMAND ${HYPERX_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/cli_tests.sh
      $<TARGET_FILE:hyperx-train> $<TARGET_FILE:hyperx-eval>
      ${CMAKE_CURRENT_BINARY_DIR}/${name} ${case} $<TARGET_FILE:hyperx-results>
      ${MPIEXEC_EXECUTABLE})
  set_tests_properties(${name} PROPERTIES LABELS "cli" TIMEOUT 60)
endfunction()

hyperx_cli_test(cli_train_kill_resume kill_resume)
# The source the build wrote its commit into: config.json's "build" must be that.
set_tests_properties(cli_train_kill_resume PROPERTIES
  ENVIRONMENT "HYPERX_BUILD_COMMIT_SOURCE=${HYPERX_BUILD_COMMIT_SOURCE}")
hyperx_cli_test(cli_extend_keep extend_keep)
hyperx_cli_test(cli_tensorboard tensorboard)
set_tests_properties(cli_tensorboard PROPERTIES SKIP_RETURN_CODE 77)
hyperx_cli_test(cli_baselines baselines)
hyperx_cli_test(cli_bad_input bad_input)
hyperx_cli_test(cli_list list)
hyperx_cli_test(cli_results results)
hyperx_cli_test(cli_sweep sweep)
# Every environment x method for a few updates (under ASan and UBSan in the sanitize preset).
hyperx_cli_test(cli_every_method every_method)
set_tests_properties(cli_every_method PROPERTIES TIMEOUT 900)
if(HYPERX_HAVE_MUJOCO)
  set_property(TEST cli_every_method APPEND PROPERTY ENVIRONMENT "MUJOCO=1")
endif()
# SIGKILL at many moments, a full disk (an LD_PRELOAD shim failing chosen writes with ENOSPC),
# a second trainer on a locked folder: what survives is checked against an uninterrupted run.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_library(hyperx_enospc MODULE ${PROJECT_SOURCE_DIR}/tests/support/enospc.cpp)
  target_link_libraries(hyperx_enospc PRIVATE ${CMAKE_DL_LIBS})
  hyperx_cli_test(cli_crash_safety crash_safety)
  set_tests_properties(cli_crash_safety PROPERTIES TIMEOUT 300
    ENVIRONMENT "HYPERX_ENOSPC_LIB=$<TARGET_FILE:hyperx_enospc>")
endif()
if(HYPERX_HAVE_MUJOCO)
  hyperx_cli_test(cli_mujoco mujoco)
  set_tests_properties(cli_mujoco PROPERTIES TIMEOUT 300)
endif()
# Two processes with mpirun, where MPI was found (HYPERX_HAVE_MPI).
if(HYPERX_HAVE_MPI)
  hyperx_cli_test(cli_mpi mpi)
  set_tests_properties(cli_mpi PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)
  # Under the sanitizers: OpenMPI leaks some of its own memory at MPI_Finalize. Its plugins stay
  # loaded and stacks are unwound in full, so that those leaks are suppressed by library
  # (tests/sanitize/lsan_openmpi.supp) and any other leak still fails the test.
  if(HYPERX_SANITIZE)
    set_property(TEST cli_mpi APPEND PROPERTY ENVIRONMENT
      "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:verify_asan_link_order=0:fast_unwind_on_malloc=0"
      "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/sanitize/lsan_openmpi.supp"
      "OMPI_MCA_mca_base_component_disable_dlclose=1")
  endif()
endif()
