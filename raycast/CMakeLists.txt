# raycast/: Embree scenes of the map (NBV cost, eqs. 2-4) and of meshes (rendering of simulated
# cameras). Depends on geometry/.
add_library(scenic_raycast
  embree_device.cpp
  map_scene.cpp
  nbv_cost.cpp
  mesh_scene.cpp
  renderer.cpp
)
scenic_stage_options(scenic_raycast)
target_link_libraries(scenic_raycast PUBLIC scenic_geometry embree TBB::tbb)
