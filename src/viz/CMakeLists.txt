# skelfit_viz: VTK sources and actors that draw core objects (markers, trajectories, skeletons,
# the lab frame). No Qt here; the studio wraps these in its views.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore
  CommonDataModel
  CommonTransforms
  FiltersCore
  FiltersSources
  RenderingCore
  RenderingOpenGL2
  RenderingFreeType
  RenderingLabel
  RenderingAnnotation
  InteractionStyle)

file(GLOB SKELFIT_VIZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(skelfit_viz STATIC ${SKELFIT_VIZ_SOURCES})
target_include_directories(skelfit_viz PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skelfit_viz
  PUBLIC skelfit_core
    VTK::CommonCore VTK::RenderingCore
  PRIVATE
    VTK::CommonDataModel VTK::CommonTransforms VTK::FiltersCore VTK::FiltersSources
    VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingLabel VTK::RenderingAnnotation
    VTK::InteractionStyle)
set_target_properties(skelfit_viz PROPERTIES POSITION_INDEPENDENT_CODE ON)
vtk_module_autoinit(TARGETS skelfit_viz MODULES
  VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingLabel VTK::InteractionStyle)
