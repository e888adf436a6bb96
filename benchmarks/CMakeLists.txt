# Kernel benchmarks (Google Benchmark). Run them with tools/run.sh; see docs/performance.md.
find_package(benchmark REQUIRED)

# Flags shared by the benchmark executables. -march=native lives here and not on hyperx::hyperx:
# benchmarks run on the machine that built them, the installed headers must stay portable.
add_library(hyperx_benchmark_options INTERFACE)
target_link_libraries(hyperx_benchmark_options INTERFACE hyperx::hyperx hyperx_project_options
                                                         benchmark::benchmark)
if(HYPERX_NATIVE_BENCHMARKS AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(hyperx_benchmark_options INTERFACE -march=native)
  # See HYPERX_GCC12_AVX512_WORKAROUND in the top-level CMakeLists.txt.
  target_compile_options(hyperx_benchmark_options INTERFACE ${HYPERX_GCC12_AVX512_WORKAROUND})
endif()

add_executable(hyperx_kernel_benchmarks kernels.cpp)
target_link_libraries(hyperx_kernel_benchmarks PRIVATE hyperx_benchmark_options)

# The belief model's update, encoder step and re-encoding at the Treasure Mountain preset.
add_executable(hyperx_vae_benchmarks vae_update.cpp)
target_link_libraries(hyperx_vae_benchmarks PRIVATE hyperx_benchmark_options)

# One PPO update (2400 samples, 2 epochs x 8 minibatches) and acting for 16 environments.
add_executable(hyperx_ppo_benchmarks ppo_update.cpp)
target_link_libraries(hyperx_ppo_benchmarks PRIVATE hyperx_benchmark_options)

# The hyper-state bonus for one rollout batch (2400 hyper-states) and one predictor update.
add_executable(hyperx_bonus_benchmarks bonus.cpp)
target_link_libraries(hyperx_bonus_benchmarks PRIVATE hyperx_benchmark_options)

# Frames per second of the whole meta-training loop at each preset, with the share per phase.
# The allocation counter of the tests (tests/support/alloc_counter.cpp) gives allocs/iter.
add_executable(hyperx_training_benchmarks training_fps.cpp
                                          ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_link_libraries(hyperx_training_benchmarks PRIVATE hyperx_benchmark_options)
target_include_directories(hyperx_training_benchmarks PRIVATE ${PROJECT_SOURCE_DIR}/tests)
set_target_properties(hyperx_training_benchmarks PROPERTIES UNITY_BUILD ${HYPERX_UNITY_BUILD})
# Every method on the navigation tasks from hyperx::agents (and the MuJoCo tasks' from
# hyperx_mujoco_agents, below), where the prebuilt agents have the benchmarks' vector flags
# (Eigen's alignment follows them).
set(prebuilt_agents_fit OFF)
if((HYPERX_NATIVE_EXAMPLES OR HYPERX_NATIVE) AND HYPERX_NATIVE_BENCHMARKS)
  set(prebuilt_agents_fit ON)
endif()
if(prebuilt_agents_fit AND TARGET hyperx_agents)
  target_link_libraries(hyperx_training_benchmarks PRIVATE hyperx_agents)
endif()

# Environment steps per second through VecEnv (N = 16).
add_executable(hyperx_env_benchmarks env_steps.cpp)
target_link_libraries(hyperx_env_benchmarks PRIVATE hyperx_benchmark_options)

# The MuJoCo tasks' rows, where MuJoCo was found: their environments and physics in
# hyperx_env_benchmarks, their training loops in a second translation unit of
# hyperx_training_benchmarks.
if(HYPERX_HAVE_MUJOCO)
  target_sources(hyperx_training_benchmarks PRIVATE training_fps_mujoco.cpp)
  foreach(target hyperx_training_benchmarks hyperx_env_benchmarks)
    target_link_libraries(${target} PRIVATE mujoco::mujoco)
    target_compile_definitions(${target} PRIVATE HYPERX_HAVE_MUJOCO)
  endforeach()
  if(prebuilt_agents_fit AND TARGET hyperx_mujoco_agents)
    target_link_libraries(hyperx_training_benchmarks PRIVATE hyperx_mujoco_agents)
  endif()
endif()

# Eigen GEMM against OpenBLAS sgemm at the same shapes: the evidence for not depending on an
# external BLAS. Optional, built only where OpenBLAS (Debian: libopenblas-dev) is installed.
find_package(OpenBLAS CONFIG QUIET)
if(OpenBLAS_FOUND)
  add_executable(hyperx_gemm_blas_benchmarks gemm_blas.cpp)
  target_include_directories(hyperx_gemm_blas_benchmarks SYSTEM PRIVATE ${OpenBLAS_INCLUDE_DIRS})
  target_link_libraries(hyperx_gemm_blas_benchmarks PRIVATE hyperx_benchmark_options
                                                            ${OpenBLAS_LIBRARIES})
  # The same kernels with Eigen's own switch EIGEN_USE_BLAS, which sends its large products to
  # the BLAS: what an application gets by opting in, without any change to hyperx.
  add_executable(hyperx_kernel_benchmarks_eigen_blas kernels.cpp)
  target_compile_definitions(hyperx_kernel_benchmarks_eigen_blas PRIVATE EIGEN_USE_BLAS)
  target_link_libraries(hyperx_kernel_benchmarks_eigen_blas PRIVATE hyperx_benchmark_options
                                                                    ${OpenBLAS_LIBRARIES})
  message(STATUS "hyperx: OpenBLAS ${OpenBLAS_VERSION} found, building the BLAS benchmarks")
else()
  message(STATUS "hyperx: OpenBLAS not found, the BLAS benchmarks are not built")
endif()
