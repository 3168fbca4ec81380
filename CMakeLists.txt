cmake_minimum_required(VERSION 3.25)
# VTK's CMake package looks up MPI, which needs the C language enabled.
project(skelfit VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(SKELFIT_BUILD_STUDIO "Build the Qt/VTK workstation" ON)
option(SKELFIT_BUILD_TESTS "Build the test suite" ON)
option(SKELFIT_BUILD_BENCHMARKS "Build the benchmarks" ON)
set(SKELFIT_SANITIZER "" CACHE STRING "Sanitizer to build with: address, undefined or empty")

add_compile_options(-Wall -Wextra)
if(SKELFIT_SANITIZER)
  add_compile_options(-fsanitize=${SKELFIT_SANITIZER} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SKELFIT_SANITIZER})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# Where the bundled templates, marker sets and demo session live in the source tree.
set(SKELFIT_RESOURCE_DIR ${CMAKE_SOURCE_DIR}/resources)

add_subdirectory(src/core)
if(EXISTS ${CMAKE_SOURCE_DIR}/src/solver/CMakeLists.txt)
  add_subdirectory(src/solver)
endif()
if(EXISTS ${CMAKE_SOURCE_DIR}/src/envelope/CMakeLists.txt)
  add_subdirectory(src/envelope)
endif()
add_subdirectory(src/cli)
if(SKELFIT_BUILD_STUDIO)
  add_subdirectory(src/viz)
  add_subdirectory(src/app)
endif()

if(SKELFIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
