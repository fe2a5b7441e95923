# The user's entry point: `scenic <command>`.
add_executable(scenic scenic_main.cpp demo_command.cpp)
scenic_stage_options(scenic)
target_link_libraries(scenic PRIVATE scenic_geometry)
