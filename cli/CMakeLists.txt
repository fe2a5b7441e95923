# The user's entry point: `scenic <command>`.
add_executable(scenic scenic_main.cpp demo_command.cpp render_command.cpp recon_command.cpp experiment_command.cpp
               experiment_options.cpp sweep_command.cpp serve_command.cpp view_command.cpp args.cpp process.cpp)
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

# The browser viewer (`scenic view`, `scenic serve --http-port`) at <bin>/../share/scenic/viewer/:
# its page and scripts, and three.js from the npm packages its lock file pins (scripts/setup runs
# `npm ci` in viewer/). Without them the viewer commands say what is missing.
file(GLOB SCENIC_VIEWER_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/viewer/*.html ${PROJECT_SOURCE_DIR}/viewer/*.js
     ${PROJECT_SOURCE_DIR}/viewer/*.css)
foreach(file ${SCENIC_VIEWER_FILES})
  get_filename_component(name ${file} NAME)
  configure_file(${file} ${CMAKE_BINARY_DIR}/share/scenic/viewer/${name} COPYONLY)
endforeach()
set(SCENIC_THREE ${PROJECT_SOURCE_DIR}/viewer/node_modules/three)
if(EXISTS ${SCENIC_THREE}/build/three.module.js)
  configure_file(${SCENIC_THREE}/build/three.module.js ${CMAKE_BINARY_DIR}/share/scenic/viewer/vendor/three.module.js COPYONLY)
  configure_file(${SCENIC_THREE}/examples/jsm/controls/OrbitControls.js
                 ${CMAKE_BINARY_DIR}/share/scenic/viewer/vendor/OrbitControls.js COPYONLY)
else()
  message(WARNING "viewer/node_modules/three is missing (run scripts/setup): the viewer will not work")
endif()

# `cmake --install build --prefix P`: P/bin/scenic and P/share/scenic/ (the sweep's workflow and
# figure scripts, the viewer), the layout `Installed()` (cli/args.h) looks for.
install(TARGETS scenic RUNTIME DESTINATION bin)
install(DIRECTORY ${CMAKE_BINARY_DIR}/share/scenic DESTINATION share)
