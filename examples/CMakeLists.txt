# Example programs. Each links only the header-only library.
add_executable(hyperx-rollout-pictures rollout_pictures.cpp)
target_link_libraries(hyperx-rollout-pictures PRIVATE hyperx::hyperx hyperx_project_options)
