cmake_minimum_required(VERSION 3.22)
project(scenic VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Build settings
# ---------------------------------------------------------------------------
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SCENIC_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(SCENIC_BUILD_TESTS "Build the tests (GoogleTest) and register them with ctest" ON)
option(SCENIC_BUILD_BENCHMARKS "Build the bench_* programs (Google Benchmark)" ON)
set(SCENIC_SANITIZE "" CACHE STRING "Comma-separated sanitizers, e.g. address,undefined")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings apply to our targets only (third-party headers are included as SYSTEM).
set(SCENIC_WARNINGS -Wall -Wextra -Wpedantic)
set(SCENIC_OPT_FLAGS "")
if(SCENIC_NATIVE)
  list(APPEND SCENIC_OPT_FLAGS -march=native)
endif()
if(SCENIC_SANITIZE)
  add_compile_options(-fsanitize=${SCENIC_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SCENIC_SANITIZE})
endif()

# ---------------------------------------------------------------------------
# Dependencies: Debian 12 packages only (scripts/setup installs them)
# ---------------------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(octomap REQUIRED)
find_package(TBB REQUIRED)
if(SCENIC_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(SCENIC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
find_package(Threads REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video calib3d features2d)
find_package(nlohmann_json 3 REQUIRED)
find_package(ompl REQUIRED)

# ---------------------------------------------------------------------------
# Stages. Each folder is one library (alias scenic::<stage>) that links only the stages before it
# in the data flow (README.md and docs/architecture.md, "Architecture"):
#   geometry -> io
#   geometry -> raycast -> planning ;  geometry -> recon
#   planning + recon -> mission -> experiment ;  mission + io -> server ;  cli on top
# A stage's public include directory holds a link to its own folder only, so a stage sees the
# headers of exactly the stages it links: an include against the order fails to compile.
# ---------------------------------------------------------------------------
function(scenic_stage target stage)
  set(view ${CMAKE_BINARY_DIR}/stage_views/${stage})
  if(NOT EXISTS ${view}/${stage})
    file(MAKE_DIRECTORY ${view})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${stage} ${view}/${stage} SYMBOLIC)
  endif()
  target_compile_options(${target} PRIVATE ${SCENIC_WARNINGS} ${SCENIC_OPT_FLAGS})
  target_include_directories(${target} PUBLIC ${view})
  add_library(scenic::${stage} ALIAS ${target})
endfunction()

# Programs above every stage (the CLI, tests, benchmarks) see the whole tree.
function(scenic_stage_options target)
  target_compile_options(${target} PRIVATE ${SCENIC_WARNINGS} ${SCENIC_OPT_FLAGS})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
endfunction()

# The version, written once (project() above), for the code as scenic/version.h.
configure_file(cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/scenic/version.h @ONLY)

add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(raycast)
add_subdirectory(recon)
add_subdirectory(planning)
add_subdirectory(mission)
add_subdirectory(experiment)
add_subdirectory(server)
if(SCENIC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
add_subdirectory(cli)

if(SCENIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
