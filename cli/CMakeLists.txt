# The user's entry point: `scenic <command>`.
add_executable(scenic scenic_main.cpp demo_command.cpp render_command.cpp recon_command.cpp experiment_command.cpp
               sweep_command.cpp serve_command.cpp args.cpp)
scenic_stage_options(scenic)
target_link_libraries(scenic PRIVATE scenic_geometry scenic_raycast scenic_recon scenic_experiment scenic_server scenic_json_io
                      nlohmann_json::nlohmann_json TBB::tbb ${OpenCV_LIBS})
target_include_directories(scenic SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# `scenic sweep` finds its workflow and figure scripts at <bin>/../share/scenic/ (copied again
# whenever the sources change).
foreach(file workflow/Snakefile scripts/plot_sweep.py scripts/plot_experiment.py)
  get_filename_component(name ${file} NAME)
  configure_file(${PROJECT_SOURCE_DIR}/${file} ${CMAKE_BINARY_DIR}/share/scenic/${name} COPYONLY)
endforeach()
