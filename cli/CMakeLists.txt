# The user's entry point: `scenic <command>`.
add_executable(scenic scenic_main.cpp demo_command.cpp render_command.cpp recon_command.cpp experiment_command.cpp serve_command.cpp args.cpp)
scenic_stage_options(scenic)
target_link_libraries(scenic PRIVATE scenic_geometry scenic_raycast scenic_recon scenic_experiment scenic_server nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(scenic SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
