# skelfit_envelope: skin/envelope mesh over a fitted skeleton. Depends on skelfit_core; OpenMesh
# (mesh cleaning, smoothing, decimation) and VTK (polygonisation) stay inside the .cpp files, and
# tinygltf (glTF 2.0 binary export) is compiled once in skelfit_tinygltf.
find_package(OpenMesh REQUIRED)
find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel FiltersCore)

# tinygltf is header-only: one translation unit holds its implementation (no image codecs).
add_library(skelfit_tinygltf STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/TinyGltf.cpp)
target_compile_definitions(skelfit_tinygltf PUBLIC TINYGLTF_NO_STB_IMAGE
  TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(skelfit_tinygltf PUBLIC nlohmann_json::nlohmann_json)
set_target_properties(skelfit_tinygltf PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB SKELFIT_ENVELOPE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM SKELFIT_ENVELOPE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/TinyGltf.cpp)
add_library(skelfit_envelope STATIC ${SKELFIT_ENVELOPE_SOURCES})
target_include_directories(skelfit_envelope PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skelfit_envelope PUBLIC skelfit_core Eigen3::Eigen
  PRIVATE OpenMeshTools OpenMeshCore ${VTK_LIBRARIES} skelfit_tinygltf Threads::Threads)
# OpenMesh's headers use M_PI and friends.
target_compile_definitions(skelfit_envelope PRIVATE _USE_MATH_DEFINES)
set_target_properties(skelfit_envelope PROPERTIES POSITION_INDEPENDENT_CODE ON)
