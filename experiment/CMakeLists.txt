# experiment/: the offline experiment of section 4.1 (`scenic experiment`, `scenic sweep`): the
# simulated world (scene, dataset, ground truth), the loop over the mission core, metrics and
# writers, the aggregate over seeds and studies. Depends on mission/ and the stages below it.
add_library(scenic_experiment STATIC
  dataset.cpp
  world.cpp
  world_cache.cpp
  run.cpp
  active_loop.cpp
  trace.cpp
  outputs.cpp
  experiment.cpp
  aggregate.cpp
  study.cpp
)
scenic_stage(scenic_experiment experiment)
target_link_libraries(scenic_experiment PUBLIC scenic_mission scenic_planning scenic_recon scenic_raycast nlohmann_json::nlohmann_json)
