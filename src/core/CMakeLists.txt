# skelfit_core: data model and file formats. Eigen, a header-only JSON parser and pugixml (Vicon
# subject files) only.
file(GLOB SKELFIT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skelfit_core STATIC ${SKELFIT_CORE_SOURCES})
target_include_directories(skelfit_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(pugixml REQUIRED)
target_link_libraries(skelfit_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE pugixml::pugixml)
target_compile_definitions(skelfit_core PRIVATE
  SKELFIT_SOURCE_RESOURCE_DIR="${SKELFIT_RESOURCE_DIR}"
  SKELFIT_VERSION="${PROJECT_VERSION}")
set_target_properties(skelfit_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
