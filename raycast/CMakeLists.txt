# raycast/: Embree scenes of the map (NBV cost, eqs. 2-4) and of meshes (rendering of simulated
# cameras). Depends on geometry/.
add_library(scenic_raycast
  embree_device.cpp
  map_scene.cpp
  map_scene_intersect.cpp
  nbv_cost.cpp
  mesh_scene.cpp
  renderer.cpp
  visibility.cpp
  ray_march.cpp
  exploration_gain.cpp
  map_depth.cpp
  map_covisibility.cpp
)
scenic_stage(scenic_raycast raycast)
target_link_libraries(scenic_raycast PUBLIC scenic_geometry embree TBB::tbb)
# The per-hit loop of eqs. 2-3 must vectorise. GCC 12 keeps it scalar with -fmath-errno (a
# branch to sqrtf for negative inputs, impossible here: a sum of squares), -ftrapping-math (the
# clamp before exp is not if-converted) and -frounding-math (which CGAL's target adds to everyone
# linking geometry; this file does no exact geometry). None of them matters to this file.
set_source_files_properties(nbv_cost.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math;-fno-rounding-math")
