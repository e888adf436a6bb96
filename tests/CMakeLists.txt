find_package(GTest REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
include(GoogleTest)

# Few, focused executables: header-only templates compile slowly.
# hyperx_add_test(<name> <sources...> [LABELS <labels...>])
function(hyperx_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LABELS")
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE hyperx::hyperx hyperx_project_options GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    HYPERX_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(arg_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${arg_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# core/ and optim/: RNG, running statistics, errors, Adam, clipping, schedules, determinism.
hyperx_add_test(hyperx_core_tests
  core/test_rng.cpp
  core/test_running_mean_std.cpp
  core/test_errors.cpp
  core/test_archive.cpp
  optim/test_optim.cpp)

# nn/: finite-difference gradient checks in double for every module and one composite.
hyperx_add_test(hyperx_nn_tests
  nn/test_gradients.cpp
  nn/test_modules.cpp)

# env/: the paper's environments, the BAMDP wrapper, the vector runner.
hyperx_add_test(hyperx_env_tests
  env/test_environments.cpp
  env/test_bamdp.cpp
  viz/test_png.cpp)

# vae/: the belief model (encoder, decoders, ELBO, buffer).
hyperx_add_test(hyperx_vae_tests vae/test_vae.cpp vae/test_vae_learning.cpp)

# rl/: actor-critic, rollout storage and GAE, PPO.
hyperx_add_test(hyperx_rl_tests rl/test_ppo.cpp rl/test_ppo_fixture.cpp)
target_link_libraries(hyperx_rl_tests PRIVATE nlohmann_json::nlohmann_json)

# A learning run of seconds, labelled `slow` (ctest -LE slow skips it).
hyperx_add_test(hyperx_rl_learning_tests rl/test_ppo_learning.cpp LABELS slow)

# bonus/: random prior functions, novelty and error bonuses, composition.
hyperx_add_test(hyperx_bonus_tests bonus/test_bonus.cpp bonus/test_rnd_fixture.cpp)
target_link_libraries(hyperx_bonus_tests PRIVATE nlohmann_json::nlohmann_json)

# agent: configuration by name, compositions, determinism, checkpoints and resume, metrics.
hyperx_add_test(hyperx_agent_tests agent/test_agent.cpp)

# PyTorch fixtures (tests/data/*.json, written by tools/make_fixtures.py).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/test_torch_fixtures.cpp)
  set(fixture_sources nn/test_torch_fixtures.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vae/test_vae_fixture.cpp)
    list(APPEND fixture_sources vae/test_vae_fixture.cpp)
  endif()
  hyperx_add_test(hyperx_fixture_tests ${fixture_sources})
  target_link_libraries(hyperx_fixture_tests PRIVATE nlohmann_json::nlohmann_json)
endif()

# The installed package works for a downstream project: install into a scratch prefix, then
# configure and build tests/consumer against it with find_package(hyperx CONFIG REQUIRED).
add_test(NAME install_and_consume
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_check
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_install.cmake)
set_tests_properties(install_and_consume PROPERTIES LABELS "install" TIMEOUT 600)

# cli/: hyperx-train and hyperx-eval end to end (kill and resume, bad input, --list). They are
# registered by examples/CMakeLists.txt, which defines the programs and is configured after this.
