# skelfit_app: the Qt workstation (main window, models, views) and the skelfit-studio program.
find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets Concurrent)
find_package(VTK 9.1 REQUIRED COMPONENTS GUISupportQt InteractionWidgets RenderingAnnotation
  RenderingOpenGL2 ChartsCore ViewsContext2D RenderingContext2D RenderingContextOpenGL2)

set(CMAKE_AUTOMOC ON)
set(CMAKE_AUTOUIC ON)
set(CMAKE_AUTOUIC_SEARCH_PATHS ${CMAKE_SOURCE_DIR}/ui)

# The sources are grouped by what they are, the public headers beside them in the same groups
# (include/skelfit/app/<group>/): document (the data model, its edits, loading), models (Qt item
# models), jobs (work off the GUI thread, exports), view (the 3D view, the timeline, drawing
# helpers) and panels (the main window, its docks and toolbars). src/detail holds private headers.
set(SKELFIT_APP_GROUPS document models jobs view panels)
set(SKELFIT_APP_SOURCES)
set(SKELFIT_APP_HEADERS)
foreach(group IN LISTS SKELFIT_APP_GROUPS)
  file(GLOB group_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${group}/*.cpp)
  # Headers with Q_OBJECT live apart from their sources: list them so that moc sees them.
  file(GLOB group_headers CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/include/skelfit/app/${group}/*.h)
  list(APPEND SKELFIT_APP_SOURCES ${group_sources})
  list(APPEND SKELFIT_APP_HEADERS ${group_headers})
endforeach()
file(GLOB SKELFIT_APP_PRIVATE_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/detail/*.h)
list(APPEND SKELFIT_APP_HEADERS ${SKELFIT_APP_PRIVATE_HEADERS})
# ui/MainWindow.ui is found through CMAKE_AUTOUIC_SEARCH_PATHS from `#include "ui_MainWindow.h"`.
add_library(skelfit_app STATIC ${SKELFIT_APP_SOURCES} ${SKELFIT_APP_HEADERS})
target_include_directories(skelfit_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(skelfit_app
  PUBLIC skelfit_core skelfit_viz Qt5::Widgets
  PRIVATE Qt5::Concurrent VTK::GUISupportQt VTK::InteractionWidgets VTK::RenderingAnnotation
    VTK::RenderingOpenGL2 VTK::ChartsCore VTK::ViewsContext2D VTK::RenderingContext2D
    VTK::RenderingContextOpenGL2)
# The fitted skeleton of a project is posed frame by frame with the solver's PoseSolver; the
# solver panel runs the local and global stages; the partition panel's rigid sets come from the
# solver's Partition; the envelope is built, drawn and exported.
target_link_libraries(skelfit_app PUBLIC skelfit_solver skelfit_envelope)
target_compile_definitions(skelfit_app PRIVATE SKELFIT_APP_HAS_SOLVER=1)
set_target_properties(skelfit_app PROPERTIES POSITION_INDEPENDENT_CODE ON)
vtk_module_autoinit(TARGETS skelfit_app MODULES VTK::GUISupportQt VTK::InteractionWidgets
  VTK::RenderingOpenGL2 VTK::RenderingContextOpenGL2)

add_executable(skelfit-studio ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(skelfit-studio PRIVATE skelfit_app)
target_compile_definitions(skelfit-studio PRIVATE SKELFIT_VERSION="${PROJECT_VERSION}")
target_compile_definitions(skelfit_app PRIVATE SKELFIT_VERSION="${PROJECT_VERSION}")
