# mission/: the active-reconstruction core shared by the experiment and the server: a team of
# agents over one map (scene, evaluator, SMC estimators, pending changes, body clearing) and one
# configuration translated into every component's options. Depends on planning/, recon/ and below.
add_library(scenic_mission STATIC mission_options.cpp mission_option_table.cpp mission.cpp)
scenic_stage(scenic_mission mission)
target_link_libraries(scenic_mission PUBLIC scenic_planning scenic_recon scenic_raycast scenic_geometry)
