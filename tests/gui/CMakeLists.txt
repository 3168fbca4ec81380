# GUI tests of the studio (QtTest). Label: gui.
#
# VTK draws through OpenGL, which Qt's "offscreen" platform cannot provide here (it creates no
# GL context without an X display), so the tests run against a real X server: xvfb-run starts a
# virtual one, and Mesa renders in software.
find_package(Qt5 5.15 REQUIRED COMPONENTS Test Widgets)
set(CMAKE_AUTOMOC ON)

add_library(skelfit_gui_test_trials STATIC StudioTestTrials.cpp)
target_include_directories(skelfit_gui_test_trials PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skelfit_gui_test_trials PUBLIC skelfit_core skelfit_test_support)

find_program(SKELFIT_XVFB_RUN xvfb-run)
set(SKELFIT_GUI_SCRATCH_DIR ${CMAKE_CURRENT_BINARY_DIR}/scratch)

function(skelfit_add_gui_test name)
  add_executable(${name} ${name}.cpp)
  # skelfit_test_support: the gym generator, and the skelfit CLI to make projects with.
  target_link_libraries(${name} PRIVATE skelfit_app skelfit_gui_test_trials skelfit_test_support
    Qt5::Test)
  target_compile_definitions(${name} PRIVATE
    SKELFIT_GUI_SCRATCH_DIR="${SKELFIT_GUI_SCRATCH_DIR}"
    SKELFIT_TEST_DATA_DIR="${SKELFIT_TEST_DATA_DIR}"
    SKELFIT_STUDIO_PATH="$<TARGET_FILE:skelfit-studio>"
    SKELFIT_TEST_VERSION="${PROJECT_VERSION}")
  add_dependencies(${name} skelfit-studio skelfit)
  if(SKELFIT_XVFB_RUN)
    add_test(NAME gui.${name}
      COMMAND ${SKELFIT_XVFB_RUN} -a "--server-args=-screen 0 1920x1200x24"
        $<TARGET_FILE:${name}>)
    set(platform "QT_QPA_PLATFORM=xcb")
  else()
    # Without an X server the widgets still run, but the 3D view cannot draw.
    add_test(NAME gui.${name} COMMAND $<TARGET_FILE:${name}>)
    set(platform "QT_QPA_PLATFORM=offscreen")
  endif()
  set_tests_properties(gui.${name} PROPERTIES
    LABELS gui
    TIMEOUT 180
    # One virtual X server at a time: xvfb-run -a picks a free display number, racily.
    RESOURCE_LOCK xvfb
    ENVIRONMENT "${platform};LIBGL_ALWAYS_SOFTWARE=1;XDG_CONFIG_HOME=${CMAKE_CURRENT_BINARY_DIR}/config;SKELFIT_RESOURCES=${SKELFIT_RESOURCE_DIR}")
endfunction()

skelfit_add_gui_test(test_studio_analysis)
skelfit_add_gui_test(test_studio_document)
skelfit_add_gui_test(test_studio_editing)
skelfit_add_gui_test(test_studio_faults)
skelfit_add_gui_test(test_studio_main_window)
skelfit_add_gui_test(test_studio_project)
skelfit_add_gui_test(test_studio_saving)
skelfit_add_gui_test(test_studio_screenshot)
skelfit_add_gui_test(test_studio_solver)
skelfit_add_gui_test(test_studio_trials)
skelfit_add_gui_test(test_studio_viz)
skelfit_add_gui_test(test_studio_vicon_export)
