# server/: the socket server for external controllers (`scenic serve`): sessions over the mission
# core, the JSON-lines protocol (a table of handlers), the TCP transport, and the HTTP and
# WebSocket transport of the browser viewer (Boost.Beast). The only stage that knows sockets.
# Depends on mission/, io/ and the stages below.
find_package(Threads REQUIRED)
find_package(Boost REQUIRED)  # Beast and Asio, header-only
add_library(scenic_server STATIC session.cpp request.cpp protocol.cpp tcp_server.cpp http_server.cpp)
scenic_stage(scenic_server server)
target_compile_definitions(scenic_server PRIVATE BOOST_ASIO_NO_DEPRECATED)
target_include_directories(scenic_server SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(scenic_server PUBLIC scenic_mission scenic_json_io nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE ${OpenCV_LIBS} Boost::boost)
