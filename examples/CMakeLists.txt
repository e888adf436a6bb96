# Example programs. hyperx-rollout-pictures links only the header-only library.
add_executable(hyperx-rollout-pictures rollout_pictures.cpp)
target_link_libraries(hyperx-rollout-pictures PRIVATE hyperx::hyperx hyperx_project_options)

# hyperx-custom-belief-model: a belief model written outside the library, inside the Agent
# with the HyperX bonuses (docs/extending.md). Header-only too; its test trains a few iterations.
add_executable(hyperx-custom-belief-model custom_belief_model.cpp)
target_link_libraries(hyperx-custom-belief-model PRIVATE hyperx::hyperx hyperx_project_options)
if(HYPERX_BUILD_TESTS)
  # 1200 frames = 6 iterations of 4 x 50 steps: precollect and fit the bonus, then 5 updates.
  # PASS_REGULAR_EXPRESSION makes CTest ignore the exit code, so sh adds a last line only
  # when the program exits 0 and the expression asks for it too.
  add_test(NAME example.custom_belief_model
    COMMAND sh -c "\"$0\" --frames 1200 && echo 'exit status 0'"
      $<TARGET_FILE:hyperx-custom-belief-model>)
  set_tests_properties(example.custom_belief_model PROPERTIES LABELS "example" TIMEOUT 60
    PASS_REGULAR_EXPRESSION "updates: [1-9][0-9]*\n.*exit status 0")
endif()

# hyperx-custom-environment: an environment written outside the library, trained by HyperX,
# checkpointed, resumed, evaluated and deployed (docs/custom-environment.md). Its test runs it
# briefly.
add_executable(hyperx-custom-environment custom_environment.cpp)
target_link_libraries(hyperx-custom-environment PRIVATE hyperx::hyperx hyperx_project_options)
if(HYPERX_BUILD_TESTS)
  add_test(NAME example.custom_environment
    COMMAND sh -c "\"$0\" --frames 4000 --out \"$1\" && echo 'exit status 0'"
      $<TARGET_FILE:hyperx-custom-environment> ${CMAKE_CURRENT_BINARY_DIR}/custom_environment)
  set_tests_properties(example.custom_environment PROPERTIES LABELS "example" TIMEOUT 120
    PASS_REGULAR_EXPRESSION "resumed to [0-9]+ frames; on 100 fresh tasks:  episode 1 return -?[0-9.]+, success [0-9]+%  episode 2 .*deployed, goal -5: return -?[0-9.]+, positions -?[0-9]+ .*deployed, goal \\+5: .*exit status 0")
endif()

# hyperx-train and hyperx-eval: the command-line trainer and evaluator. Their drivers (one
# source per environment: the callbacks, evaluation and run files for its methods) are built
# once into hyperx_trainers and linked by both programs.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_library(hyperx_trainers STATIC
  train_treasure_mountain.cpp
  train_gridworld.cpp
  train_point_robot.cpp
  run_files.cpp)
target_include_directories(hyperx_trainers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# The commit the programs are built from, recorded in every run's config.json ("build"):
# cmake/build_commit.cmake writes it at every build (and once now, so that the file exists),
# into a source of its own that no unity build takes in, so a new commit recompiles only it.
set(HYPERX_BUILD_COMMIT_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/build_commit.cpp)
set(HYPERX_BUILD_COMMIT_COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DOUTPUT=${HYPERX_BUILD_COMMIT_SOURCE} -P ${PROJECT_SOURCE_DIR}/cmake/build_commit.cmake)
execute_process(COMMAND ${HYPERX_BUILD_COMMIT_COMMAND})
add_custom_target(hyperx_build_commit COMMAND ${HYPERX_BUILD_COMMIT_COMMAND}
  BYPRODUCTS ${HYPERX_BUILD_COMMIT_SOURCE} VERBATIM)
set_source_files_properties(${HYPERX_BUILD_COMMIT_SOURCE} PROPERTIES GENERATED ON
  SKIP_UNITY_BUILD_INCLUSION ON)
target_sources(hyperx_trainers PRIVATE ${HYPERX_BUILD_COMMIT_SOURCE})
add_dependencies(hyperx_trainers hyperx_build_commit)
# The drivers share the callbacks, the run files and the command line: one translation unit.
set_target_properties(hyperx_trainers PROPERTIES UNITY_BUILD ${HYPERX_UNITY_BUILD})
# Every method on the navigation tasks comes compiled from hyperx::agents.
if(TARGET hyperx_agents)
  target_link_libraries(hyperx_trainers PUBLIC hyperx_agents)
endif()
target_link_libraries(hyperx_trainers
  PUBLIC hyperx::hyperx
  PRIVATE hyperx_project_options nlohmann_json::nlohmann_json)
# The MuJoCo tasks, where MuJoCo was found (the programs then know --env sparse_cheetah_dir and
# sparse_ant_goal; without it they name the missing package).
if(HYPERX_HAVE_MUJOCO)
  target_sources(hyperx_trainers PRIVATE train_sparse_cheetah_dir.cpp train_sparse_ant_goal.cpp)
  target_link_libraries(hyperx_trainers PUBLIC mujoco::mujoco)
  target_compile_definitions(hyperx_trainers PUBLIC HYPERX_HAVE_MUJOCO)
  if(TARGET hyperx_mujoco_agents)  # their agents, compiled once
    target_link_libraries(hyperx_trainers PUBLIC hyperx_mujoco_agents)
  endif()
endif()

# The trainer runs where it is built, like the benchmarks: -march=native lets Eigen use the
# machine's vector units (AVX2/AVX-512 instead of SSE2: the GEMMs run 2-4x faster).
if(HYPERX_NATIVE_EXAMPLES AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(hyperx_trainers PRIVATE -march=native ${HYPERX_GCC12_AVX512_WORKAROUND})
endif()

add_executable(hyperx-train train_main.cpp)
target_link_libraries(hyperx-train PRIVATE hyperx_trainers hyperx_project_options CLI11::CLI11)
if(HYPERX_HAVE_MPI)
  target_link_libraries(hyperx-train PRIVATE MPI::MPI_CXX)
  target_compile_definitions(hyperx-train PRIVATE HYPERX_HAVE_MPI)
endif()
add_executable(hyperx-eval eval_main.cpp)
target_link_libraries(hyperx-eval PRIVATE hyperx_trainers hyperx_project_options CLI11::CLI11)

# hyperx-probe: a trained Treasure Mountain HyperX agent's bonuses on scripted climb and circle
# paths (docs/results.md).
add_executable(hyperx-probe probe_main.cpp)
target_link_libraries(hyperx-probe PRIVATE hyperx_trainers hyperx_project_options CLI11::CLI11)

# hyperx-results: learning curves and tables from a folder of runs (docs/results.md).
add_executable(hyperx-results results_main.cpp)
target_link_libraries(hyperx-results PRIVATE hyperx_trainers hyperx_project_options CLI11::CLI11)

# Their tests live in tests/cli/ but are registered here, where the targets exist (the
# top-level CMakeLists.txt configures tests/ before examples/).
if(HYPERX_BUILD_TESTS)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/cli ${PROJECT_BINARY_DIR}/tests/cli)
endif()

# hyperx_fuzz_loaders: mutation fuzzing of the --set, --config, config.json and checkpoint
# loaders (tests/fuzz), under ASan and UBSan where the compiler has them; a bounded run in CTest.
if(HYPERX_BUILD_TESTS)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined")
  check_cxx_source_compiles("int main() { return 0; }" HYPERX_HAVE_SANITIZERS)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  add_executable(hyperx_fuzz_loaders ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_loaders.cpp
    run_files.cpp ${HYPERX_BUILD_COMMIT_SOURCE})
  add_dependencies(hyperx_fuzz_loaders hyperx_build_commit)
  target_include_directories(hyperx_fuzz_loaders PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(hyperx_fuzz_loaders PRIVATE hyperx::hyperx hyperx_project_options
    nlohmann_json::nlohmann_json)
  # -O1, as sanitizer builds usually are: the driver is the largest translation unit of the
  # build, and at -O3 under the sanitizers it took 4 minutes of CPU to compile (1.6 at -O1).
  set_source_files_properties(${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_loaders.cpp PROPERTIES
    COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU,Clang>:-O1>)
  if(HYPERX_HAVE_SANITIZERS AND NOT HYPERX_SANITIZE)
    target_compile_options(hyperx_fuzz_loaders PRIVATE ${HYPERX_SANITIZER_FLAGS})
    target_link_options(hyperx_fuzz_loaders PRIVATE -fsanitize=address,undefined)
  elseif(NOT HYPERX_HAVE_SANITIZERS)
    message(STATUS "no ASan/UBSan in this compiler: hyperx_fuzz_loaders runs without them")
  endif()
  # A fixed number of cases per loader (10-20 s each here), no time limit: every machine
  # runs the same cases, so a result does not depend on the machine's speed.
  add_test(NAME fuzz_loaders
    COMMAND hyperx_fuzz_loaders ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus
      ${CMAKE_CURRENT_BINARY_DIR}/fuzz_work 0 1 80000,30000,20000,4000)
  set_tests_properties(fuzz_loaders PROPERTIES LABELS "fuzz" TIMEOUT 600
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()
