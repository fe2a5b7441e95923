# Tests mirror the stages; each test executable is one ctest named <stage>/<name>.
function(scenic_test stage name)
  add_executable(${name} ${stage}/${name}.cpp)
  scenic_stage_options(${name})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  add_test(NAME ${stage}/${name} COMMAND ${name})
endfunction()

scenic_test(geometry types_test scenic_geometry)
scenic_test(geometry point_fusion_test scenic_geometry)
scenic_test(geometry voxel_map_test scenic_geometry)
scenic_test(geometry octree_update_test scenic_geometry)
scenic_test(geometry voxel_index_test scenic_geometry)
scenic_test(geometry navigability_test scenic_geometry)
scenic_test(geometry map_io_test scenic_geometry)
scenic_test(geometry mesh_test scenic_geometry)
scenic_test(geometry file_io_test scenic_geometry)
scenic_test(geometry metrics_test scenic_geometry)
scenic_test(raycast nbv_cost_test scenic_raycast)
scenic_test(raycast map_scene_test scenic_raycast)
scenic_test(raycast render_test scenic_raycast)
scenic_test(raycast visibility_test scenic_raycast)
scenic_test(raycast ray_march_test scenic_raycast)
scenic_test(raycast exploration_gain_test scenic_raycast)
scenic_test(raycast map_depth_test scenic_raycast)
scenic_test(raycast map_covisibility_test scenic_raycast)
add_test(NAME cli/render_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/render_cli_test.sh $<TARGET_FILE:scenic>)
scenic_test(recon triangulation_test scenic_recon)
scenic_test(recon pair_reconstruction_test scenic_recon scenic_raycast)
scenic_test(recon rectified_stereo_test scenic_recon scenic_raycast)
scenic_test(recon plane_sweep_test scenic_recon scenic_raycast)
scenic_test(recon perspective_warp_test scenic_recon ${OpenCV_LIBS})
target_include_directories(perspective_warp_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
scenic_test(recon sweep_directions_test scenic_recon scenic_raycast)
scenic_test(recon covisibility_test scenic_recon scenic_raycast)
# Real photographs (not rendered) with known geometry: the sample data of Debian's opencv-doc.
set(SCENIC_OPENCV_SAMPLE_DATA /usr/share/doc/opencv-doc/examples/data CACHE PATH "opencv-doc's examples/data")
scenic_test(recon real_pairs_test scenic_recon ${OpenCV_LIBS})
target_include_directories(real_pairs_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(real_pairs_test PRIVATE SCENIC_OPENCV_SAMPLE_DATA="${SCENIC_OPENCV_SAMPLE_DATA}")
add_test(NAME cli/recon_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/recon_cli_test.sh $<TARGET_FILE:scenic>)
scenic_test(planning smc_goal_test scenic_planning)
scenic_test(planning stereo_cost_test scenic_planning)
scenic_test(planning planner_contract_test scenic_planning)
scenic_test(planning scenic_planner_test scenic_planning)
scenic_test(planning collaboration_test scenic_planning)
scenic_test(planning exploration_planners_test scenic_planning)
scenic_test(mission mission_test scenic_mission scenic_server)
scenic_test(mission mission_option_table_test scenic_mission scenic_server)
scenic_test(experiment experiment_test scenic_experiment)
scenic_test(experiment trace_test scenic_experiment)
scenic_test(experiment aggregate_test scenic_experiment)
scenic_test(experiment study_test scenic_experiment)
scenic_test(experiment house_scene_test scenic_experiment)
scenic_test(experiment world_test scenic_experiment)
scenic_test(experiment world_cache_test scenic_experiment)
scenic_test(experiment defaults_test scenic_experiment)
add_test(NAME cli/experiment_quick_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/experiment_quick_test.sh $<TARGET_FILE:scenic> ${PROJECT_SOURCE_DIR}/scripts/plot_experiment.py)
# `scenic sweep` through Snakemake locally and on a real single-node Slurm cluster the test starts.
add_test(NAME cli/sweep_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sweep_test.sh $<TARGET_FILE:scenic>)
set_tests_properties(cli/sweep_test PROPERTIES TIMEOUT 1200 SKIP_RETURN_CODE 77)

scenic_test(server protocol_test scenic_server)
scenic_test(server writer_first_mutex_test scenic_server)
scenic_test(server http_server_test scenic_server)
# server/: the real `scenic serve` process driven by the Python client (a separate process).
add_test(NAME server/server_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/server/server_test.py $<TARGET_FILE:scenic>)
set_tests_properties(server/server_test PROPERTIES TIMEOUT 300)
# The live view's transport: the protocol over WebSocket, watch and snapshot (its page is
# viewer/browser_test's).
add_test(NAME server/live_view_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/server/live_view_test.py $<TARGET_FILE:scenic>)
set_tests_properties(server/live_view_test PROPERTIES TIMEOUT 300)

# viewer/: the page's data layer under node's test runner; the page in a real headless Chromium
# (puppeteer-core) on a quick experiment's results and on a live server with the example client;
# and `scenic view` end to end (its routes and refusals, --screenshot).
add_test(NAME viewer/data_test COMMAND node --test ${PROJECT_SOURCE_DIR}/viewer/test/data_test.js)
add_test(NAME viewer/browser_test COMMAND node --test ${PROJECT_SOURCE_DIR}/viewer/test/browser_test.js)
set_tests_properties(viewer/browser_test PROPERTIES TIMEOUT 900 ENVIRONMENT "SCENIC=$<TARGET_FILE:scenic>")
add_test(NAME cli/view_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/view_test.py $<TARGET_FILE:scenic>)
add_test(NAME cli/arguments_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/arguments_test.sh $<TARGET_FILE:scenic>)
add_test(NAME cli/install_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(cli/view_test PROPERTIES TIMEOUT 600)

# scripts/: the study tools on hand-built runs whose answer is known.
add_test(NAME scripts/compare_seeds_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_seeds_test.py
         ${PROJECT_SOURCE_DIR}/scripts/compare_seeds.py)
add_test(NAME scripts/pair_failures_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/pair_failures_test.py
         ${PROJECT_SOURCE_DIR}/scripts/pair_failures.py)
add_test(NAME scripts/plateaus_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/plateaus_test.py
         ${PROJECT_SOURCE_DIR}/scripts/plateaus.py)
add_test(NAME scripts/loop_time_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/loop_time_test.py
         $<TARGET_FILE:scenic> ${PROJECT_SOURCE_DIR}/benchmarks/loop_time.py)

# The build itself: an include against the stage order fails to compile.
add_test(NAME cmake/stage_order_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cmake/stage_order_test.py ${CMAKE_BINARY_DIR})

# Every test's default world cache (experiment/world_cache.h) is the build's own, not the user's.
get_property(scenic_all_tests DIRECTORY PROPERTY TESTS)
set_property(TEST ${scenic_all_tests} APPEND PROPERTY ENVIRONMENT "XDG_CACHE_HOME=${CMAKE_BINARY_DIR}/test_cache")
