# A downstream project: it knows hyperx only through its installed package config.
cmake_minimum_required(VERSION 3.21)
project(hyperx_consumer LANGUAGES CXX)
find_package(hyperx 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hyperx::hyperx)
# The custom-environment example as a user builds it: from the installed package alone.
if(DEFINED HYPERX_EXAMPLES_DIR)
  add_executable(custom_environment ${HYPERX_EXAMPLES_DIR}/custom_environment.cpp)
  target_link_libraries(custom_environment PRIVATE hyperx::hyperx)
endif()
# The README's "Using the library" program, as the README writes it (check_install.cmake cuts it
# out of README.md, with a shorter run and its own folder), with the opt-in hyperx::native.
# With hyperx::agents installed, the program gets its agent from that library (readme_prebuilt);
# the header-only build (readme) is made without it, or when HYPERX_README_HEADER_ONLY asks
# (tools/readme_vs_trainer.sh times both). custom_environment above is header-only in any case.
if(DEFINED HYPERX_README_SOURCE)
  if(HYPERX_README_HEADER_ONLY OR NOT TARGET hyperx::agents)
    add_executable(readme ${HYPERX_README_SOURCE})
    target_link_libraries(readme PRIVATE hyperx::hyperx hyperx::native)
  endif()
  if(TARGET hyperx::agents)
    add_executable(readme_prebuilt ${HYPERX_README_SOURCE})
    target_link_libraries(readme_prebuilt PRIVATE hyperx::hyperx hyperx::agents)
  endif()
endif()
