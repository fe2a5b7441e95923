function(scenic_benchmark name)
  add_executable(${name} ${name}.cpp)
  scenic_stage_options(${name})
  target_link_libraries(${name} PRIVATE ${ARGN} benchmark::benchmark)
endfunction()
scenic_benchmark(bench_geometry scenic_geometry)
add_library(scenic_bench_room STATIC bench_room.cpp)
scenic_stage_options(scenic_bench_room)
target_link_libraries(scenic_bench_room PUBLIC scenic_geometry)
scenic_benchmark(bench_raycast scenic_raycast scenic_bench_room)
scenic_benchmark(bench_recon scenic_recon scenic_raycast ${OpenCV_LIBS})
target_include_directories(bench_recon SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})  # BM_SweepPlaneTile's OpenCV path
scenic_benchmark(bench_planning scenic_planning scenic_bench_room)
# The stereo grid (reconstruction quality per pair geometry and matcher; not a timing benchmark).
add_executable(stereo_grid stereo_grid.cpp)
scenic_stage_options(stereo_grid)
target_link_libraries(stereo_grid PRIVATE scenic_experiment scenic_recon scenic_raycast nlohmann_json::nlohmann_json)
# The SMC goal's iteration on maps the experiment wrote (<label>_map.scmap): growth with the map
# and the particles (docs/performance.md, "Scale").
scenic_benchmark(bench_smc_scale scenic_mission)
