# geometry/: types, the voxel map, spatial queries, meshes and metrics.
# Depends on third-party libraries only.
add_library(scenic_geometry
  types.cpp
  point_fusion.cpp
  voxel_map.cpp
  voxel_map_update.cpp
  octree_update.cpp
  voxel_index.cpp
  navigability.cpp
  map_io.cpp
  file_io.cpp
  mesh.cpp
  metrics.cpp
  scenes.cpp
  house_scene.cpp
  surface_cells.cpp
)
scenic_stage(scenic_geometry geometry)
target_include_directories(scenic_geometry SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_include_directories(scenic_geometry PUBLIC ${CMAKE_BINARY_DIR}/generated)  # scenic/version.h
target_link_libraries(scenic_geometry PUBLIC Eigen3::Eigen CGAL::CGAL TBB::tbb ${OCTOMAP_LIBRARIES})
