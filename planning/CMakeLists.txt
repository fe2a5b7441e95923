# planning/: SMC NBV goal (section 3.2.1); later the stereo cost, scenic planner, collaboration
# and OMPL baselines. Depends on geometry/ and raycast/.
add_library(scenic_planning
  state_space.cpp
  planner.cpp
  smc_goal.cpp
  stereo_cost.cpp
  scenic_planner.cpp
  ompl_planners.cpp
  collaboration.cpp
  execution.cpp
  planner_registry.cpp
  rhnbv_planner.cpp
  frontier_planner.cpp
)
scenic_stage(scenic_planning planning)
target_include_directories(scenic_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(scenic_planning PUBLIC scenic_geometry scenic_raycast PRIVATE ${OMPL_LIBRARIES})
