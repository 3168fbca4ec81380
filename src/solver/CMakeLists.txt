# skelfit_solver: the local technique (partition, segment referentials, centre-of-rotation fits,
# bone lengths and the skeleton adjustment). Depends on skelfit_core and Ceres only.
find_package(Ceres REQUIRED)
file(GLOB SKELFIT_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skelfit_solver STATIC ${SKELFIT_SOLVER_SOURCES})
target_include_directories(skelfit_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skelfit_solver PUBLIC skelfit_core Eigen3::Eigen Ceres::ceres
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
set_target_properties(skelfit_solver PROPERTIES POSITION_INDEPENDENT_CODE ON)
