# io/: the JSON adapters for cameras and poses that the command line and the server share.
# Depends on geometry/ (the types) and nlohmann-json.
add_library(scenic_json_io STATIC json_io.cpp)
scenic_stage(scenic_json_io io)
target_link_libraries(scenic_json_io PUBLIC scenic_geometry nlohmann_json::nlohmann_json)
