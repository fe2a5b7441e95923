# recon/: image pairs to points with covariances (section 3.1). Depends on geometry/ only; its
# tests render pairs with raycast/.
add_library(scenic_recon
  triangulation.cpp
  pair_reconstruction.cpp
  pair_matching.cpp
  rectified_stereo.cpp
  plane_sweep.cpp
  plane_sweep_checks.cpp
  plane_sweep_families.cpp
  plane_sweep_window.cpp
  perspective_warp.cpp
  sweep_directions.cpp
  photometric.cpp
  covisibility.cpp
  synthetic_sensor.cpp
)
scenic_stage(scenic_recon recon)
target_include_directories(scenic_recon SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(scenic_recon PUBLIC scenic_geometry PRIVATE ${OpenCV_LIBS})
# The sweep's warp reproduces OpenCV's arithmetic bit for bit, which a fused multiply-add would
# change (perspective_warp.h).
set_source_files_properties(perspective_warp.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno")
