# server/: the socket server for external controllers (`scenic serve`) and the JSON adapters the
# command line shares. The only stage that knows JSON and sockets. Depends on every stage below.
find_package(Threads REQUIRED)
add_library(scenic_server STATIC json_io.cpp session.cpp protocol.cpp tcp_server.cpp)
scenic_stage_options(scenic_server)
target_compile_definitions(scenic_server PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
target_include_directories(scenic_server SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(scenic_server PUBLIC scenic_planning scenic_recon scenic_raycast scenic_geometry
                      nlohmann_json::nlohmann_json Threads::Threads PRIVATE ${OpenCV_LIBS})
