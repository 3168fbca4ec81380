# Render tests (label render): the viz layer's actors drawn by VTK into an off-screen window and
# compared with reviewed PNG baselines in baselines/, with a tolerance. A failing comparison
# writes the image it got and a difference image into output/ of this build folder.
# SKELFIT_UPDATE_RENDER_BASELINES=1 writes the images into baselines/ instead (review them).
#
# VTK draws through OpenGL, which needs an X display here: xvfb-run starts a virtual one and Mesa
# renders in software (as for the GUI tests).
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel RenderingCore
  RenderingOpenGL2 IOImage)

add_executable(skelfit_render_tests test_render_baselines.cpp)
target_link_libraries(skelfit_render_tests PRIVATE skelfit_viz skelfit_envelope
  skelfit_test_support GTest::gtest_main VTK::CommonCore VTK::CommonDataModel
  VTK::RenderingCore VTK::RenderingOpenGL2 VTK::IOImage)
target_compile_definitions(skelfit_render_tests PRIVATE
  SKELFIT_RENDER_BASELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/baselines"
  SKELFIT_RENDER_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
vtk_module_autoinit(TARGETS skelfit_render_tests MODULES VTK::RenderingOpenGL2)

find_program(SKELFIT_XVFB_RUN xvfb-run)
if(SKELFIT_XVFB_RUN)
  add_test(NAME render.baselines
    COMMAND ${SKELFIT_XVFB_RUN} -a "--server-args=-screen 0 1280x1024x24"
      $<TARGET_FILE:skelfit_render_tests>)
else()
  # Without an X server every test skips, saying why.
  add_test(NAME render.baselines COMMAND $<TARGET_FILE:skelfit_render_tests>)
endif()
set_tests_properties(render.baselines PROPERTIES
  LABELS render
  TIMEOUT 180
  RESOURCE_LOCK xvfb
  ENVIRONMENT "LIBGL_ALWAYS_SOFTWARE=1;SKELFIT_RESOURCES=${SKELFIT_RESOURCE_DIR}")
