find_package(GTest REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
include(GoogleTest)

# Few, focused executables: header-only templates compile slowly.
# hyperx_add_test(<name> <sources...> [LABELS <labels...>])
function(hyperx_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LABELS")
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  set_target_properties(${name} PROPERTIES HYPERX_TEST ON  # -O2 in Release (hyperx_project_options)
    UNITY_BUILD ${HYPERX_UNITY_BUILD})  # its sources as one translation unit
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
  core/test_hardening.cpp
  optim/test_optim.cpp)

# nn/: finite-difference gradient checks in double for every module and one composite; the
# matrix products.
hyperx_add_test(hyperx_nn_tests
  nn/test_gradients.cpp
  nn/test_modules.cpp
  nn/test_products.cpp)

# env/: the paper's environments, the BAMDP wrapper, the vector runner (and that it allocates
# nothing in the steady state, with the policy's act).
hyperx_add_test(hyperx_env_tests
  env/test_environments.cpp
  env/test_bamdp.cpp
  env/test_allocations.cpp
  support/alloc_counter.cpp
  viz/test_png.cpp)

# env/mujoco: the MuJoCo tasks (models, rewards, contact forces, determinism, bad actions) and
# the belief oracle in the agent. Only where MuJoCo was found.
if(HYPERX_HAVE_MUJOCO)
  hyperx_add_test(hyperx_mujoco_tests env/test_mujoco.cpp agent/test_belief_oracle.cpp
    support/alloc_counter.cpp)
  target_link_libraries(hyperx_mujoco_tests PRIVATE mujoco::mujoco)
  if(TARGET hyperx_mujoco_agents)  # the agents, compiled once (and its vector flags)
    target_link_libraries(hyperx_mujoco_tests PRIVATE hyperx_mujoco_agents)
  endif()
endif()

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

# agent: configuration by name, compositions, determinism, checkpoints and resume, metrics;
# the baselines (RL2, Humplik et al.) and their gradients.
# ... and that one iteration allocates nothing once warmed up (every preset and method).
hyperx_add_test(hyperx_agent_tests agent/test_agent.cpp agent/test_baselines.cpp agent/test_deploy.cpp
  agent/test_no_allocation.cpp support/alloc_counter.cpp)
# Every method on the navigation tasks comes compiled from hyperx::agents (a third less to
# compile; the tests then take its vector flags).
if(TARGET hyperx_agents)
  target_link_libraries(hyperx_agent_tests PRIVATE hyperx_agents)
endif()

# PyTorch fixtures (tests/data/*.json, written by tools/make_fixtures.py).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/test_torch_fixtures.cpp)
  set(fixture_sources nn/test_torch_fixtures.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vae/test_vae_fixture.cpp)
    list(APPEND fixture_sources vae/test_vae_fixture.cpp)
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/rl2/test_rl2_fixture.cpp)
    list(APPEND fixture_sources rl2/test_rl2_fixture.cpp)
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
set_tests_properties(install_and_consume PROPERTIES LABELS "install" TIMEOUT 900)

# concepts/: an Agent whose belief model, bonus, optimizer or environment lacks one member fails
# to compile with the concept's one sentence naming it. Each case builds concepts/
# incomplete_types.cpp with -DHYPERX_CASE=<case> (a target outside `all`); the test passes if
# the build output holds the sentence. `control`, with every member, must build. One compiler
# at a time: each case is a whole agent.hpp translation unit.
# hyperx_concept_case(<case> [<regex of the expected sentence>])
function(hyperx_concept_case case)
  set(target hyperx_concept_${case})
  add_library(${target} OBJECT EXCLUDE_FROM_ALL concepts/incomplete_types.cpp)
  target_link_libraries(${target} PRIVATE hyperx::hyperx hyperx_project_options)
  target_compile_definitions(${target} PRIVATE HYPERX_CASE=${case})
  add_test(NAME concept.${case}
    COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --config $<CONFIG> --target ${target})
  set_tests_properties(concept.${case} PROPERTIES
    LABELS "concepts" RESOURCE_LOCK concept_builds TIMEOUT 600)
  if(ARGC GREATER 1)
    set_tests_properties(concept.${case} PROPERTIES PASS_REGULAR_EXPRESSION "${ARGV1}")
  endif()
endfunction()

# Compiled, never run: no optimisation (a source option comes after the targets' -O3).
set_source_files_properties(concepts/incomplete_types.cpp PROPERTIES
  COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU,Clang>:-O0>)
hyperx_concept_case(control)
hyperx_concept_case(belief_model_without_step
  [[hyperx::Agent: the belief model needs `void step\(actions, states, rewards, Matrix<S>& hidden, vae::Belief<S>& out\) const`]])
hyperx_concept_case(belief_model_without_observe
  [[hyperx::Agent: the belief model needs `void observe\(prev_states, actions, rewards, next_states, done, tasks, task_ids\)`]])
hyperx_concept_case(belief_model_without_serialize
  [[hyperx::Agent: the belief model needs `template <class Archive> void serialize\(Archive&\)` \(checkpoints\)]])
hyperx_concept_case(bonus_without_part_names
  [[hyperx::Agent: the bonus needs `static std::vector<std::string> part_names\(\)` \(the names of the parts reward\(\) reports, in order\)]])
hyperx_concept_case(bonus_without_update
  [[hyperx::Agent: the bonus needs `void update\(double frames, Model\*, Rng&\)`]])
hyperx_concept_case(optimizer_without_set_learning_rate
  [[hyperx::Agent: the optimizer needs `double learning_rate\(\) const` and `void set_learning_rate\(double\)`]])
hyperx_concept_case(optimizer_without_serialize
  [[hyperx::Agent: the optimizer needs `template <class Archive> void serialize\(Archive&\)` \(checkpoints\)]])
hyperx_concept_case(environment_without_serialize
  [[hyperx::Environment: needs `template <class Archive> void serialize\(Archive&\)` saving the task and the episode's state \(checkpoints\)]])
hyperx_concept_case(environment_without_reset
  [[hyperx::Environment: needs `Vector<double> reset\(\)` returning the first observation]])
hyperx_concept_case(environment_discrete_with_int_action
  [[hyperx::Environment: a Discrete action space needs `using Action = Index`]])
hyperx_concept_case(belief_oracle_without_belief
  [[hyperx::Agent: a belief oracle needs an environment with an exact belief \(env::HasBelief]])

# cli/: hyperx-train and hyperx-eval end to end (kill and resume, bad input, --list). They are
# registered by examples/CMakeLists.txt, which defines the programs and is configured after this.
