# recon/: image pairs to points with covariances (section 3.1). Depends on geometry/ only; its
# tests render pairs with raycast/.
add_library(scenic_recon
  triangulation.cpp
  pair_reconstruction.cpp
  pair_matching.cpp
  rectified_stereo.cpp
  plane_sweep.cpp
  sweep_directions.cpp
  photometric.cpp
  covisibility.cpp
  synthetic_sensor.cpp
)
scenic_stage(scenic_recon recon)
target_include_directories(scenic_recon SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(scenic_recon PUBLIC scenic_geometry PRIVATE ${OpenCV_LIBS})
