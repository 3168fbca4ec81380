# Test suite. Labels: unit, integration, gui, render, benchmark (ctest -L unit).
find_package(GTest REQUIRED)
include(GoogleTest)

set(SKELFIT_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

# Support code shared by tests and benchmarks: seeded gym generator, small helpers.
file(GLOB SKELFIT_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(skelfit_test_support STATIC ${SKELFIT_TEST_SUPPORT_SOURCES})
target_include_directories(skelfit_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(skelfit_test_support PUBLIC skelfit_core)
target_link_libraries(skelfit_test_support PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(skelfit_test_support PUBLIC
  SKELFIT_TEST_DATA_DIR="${SKELFIT_TEST_DATA_DIR}"
  SKELFIT_CLI_PATH="$<TARGET_FILE:skelfit>"
  SKELFIT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(TARGET skelfit_solver)
  target_link_libraries(skelfit_test_support PUBLIC skelfit_solver)
endif()

# Unit tests: one executable over tests/unit/*.cpp.
file(GLOB SKELFIT_UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(skelfit_unit_tests ${SKELFIT_UNIT_SOURCES})
target_link_libraries(skelfit_unit_tests PRIVATE skelfit_test_support GTest::gtest_main
  nlohmann_json::nlohmann_json)
if(TARGET skelfit_solver)
  target_link_libraries(skelfit_unit_tests PRIVATE skelfit_solver)
endif()
if(TARGET skelfit_envelope)
  target_link_libraries(skelfit_unit_tests PRIVATE skelfit_envelope skelfit_tinygltf)
endif()
gtest_discover_tests(skelfit_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Integration tests: run the skelfit CLI as a process.
file(GLOB SKELFIT_INTEGRATION_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/integration/*.cpp)
if(SKELFIT_INTEGRATION_SOURCES)
  add_executable(skelfit_integration_tests ${SKELFIT_INTEGRATION_SOURCES})
  target_link_libraries(skelfit_integration_tests PRIVATE skelfit_test_support GTest::gtest_main
    nlohmann_json::nlohmann_json)
  add_dependencies(skelfit_integration_tests skelfit)
  gtest_discover_tests(skelfit_integration_tests PROPERTIES LABELS integration
    DISCOVERY_TIMEOUT 60)
endif()

# Cross-checks against independent Python readers (ezc3d, bvhio), test-side only. They run with
# SKELFIT_TEST_PYTHON: scripts/test.sh passes the interpreter of the virtual environment it makes
# in build/python (tests/python-requirements.txt); by default that one when it exists, else the
# Python 3 found on the system.
file(GLOB SKELFIT_PYTHON_CHECKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*.py)
if(NOT SKELFIT_TEST_PYTHON)
  if(EXISTS ${CMAKE_BINARY_DIR}/python/bin/python)
    set(SKELFIT_TEST_PYTHON ${CMAKE_BINARY_DIR}/python/bin/python)
  else()
    find_package(Python3 COMPONENTS Interpreter)
    set(SKELFIT_TEST_PYTHON ${Python3_EXECUTABLE})
  endif()
endif()
set(SKELFIT_TEST_PYTHON ${SKELFIT_TEST_PYTHON} CACHE FILEPATH
  "Python interpreter of the cross-check tests (with tests/python-requirements.txt installed)")
foreach(check ${SKELFIT_PYTHON_CHECKS})
  get_filename_component(check_name ${check} NAME_WE)
  add_test(NAME python.${check_name}
    COMMAND ${SKELFIT_TEST_PYTHON} ${check} --skelfit $<TARGET_FILE:skelfit>
      --data ${SKELFIT_TEST_DATA_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/python-${check_name})
  set_tests_properties(python.${check_name} PROPERTIES LABELS integration)
endforeach()

# Fuzz harnesses of the core readers; their corpora are replayed by ctests (label unit).
add_subdirectory(fuzz)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gui/CMakeLists.txt AND TARGET skelfit_app)
  add_subdirectory(gui)
endif()
if(TARGET skelfit_viz AND TARGET skelfit_envelope)
  add_subdirectory(render)
endif()
if(SKELFIT_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()

# skelfit-gym: writes seeded synthetic trials and their truth (build/bin/skelfit-gym).
add_executable(skelfit-gym ${CMAKE_CURRENT_SOURCE_DIR}/tools/gym_main.cpp)
target_link_libraries(skelfit-gym PRIVATE skelfit_test_support nlohmann_json::nlohmann_json)

# skelfit-bone-accuracy: bone-length and joint-centre accuracy of the whole fit over seeded
# realistic gyms, one table row per seed (build/bin/skelfit-bone-accuracy).
add_executable(skelfit-bone-accuracy ${CMAKE_CURRENT_SOURCE_DIR}/tools/bone_accuracy_main.cpp)
target_link_libraries(skelfit-bone-accuracy PRIVATE skelfit_test_support)

# skelfit-repeatability: largest differences between fits of one generated gym with different
# thread counts and on repeats, per stage (build/bin/skelfit-repeatability).
add_executable(skelfit-repeatability ${CMAKE_CURRENT_SOURCE_DIR}/tools/repeatability_main.cpp)
target_link_libraries(skelfit-repeatability PRIVATE skelfit_test_support)

# skelfit-real-actors: fits the real actors of tests/data/real and compares them with their labs'
# skeleton and joint centres; --prepare cuts them from the labs' files (build/bin/skelfit-real-actors).
add_executable(skelfit-real-actors ${CMAKE_CURRENT_SOURCE_DIR}/tools/real_actors_main.cpp)
target_link_libraries(skelfit-real-actors PRIVATE skelfit_test_support)

# skelfit-inject-faults: writes a trial with capture faults injected (a label swap, ghosts, a
# marker that comes off, a marker missing in half the frames; build/bin/skelfit-inject-faults).
add_executable(skelfit-inject-faults ${CMAKE_CURRENT_SOURCE_DIR}/tools/inject_faults_main.cpp)
target_link_libraries(skelfit-inject-faults PRIVATE skelfit_test_support)

# skelfit-compare-fits: bone and joint-centre differences between two `skelfit fit` outputs of
# one trial (build/bin/skelfit-compare-fits).
add_executable(skelfit-compare-fits ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_fits_main.cpp)
target_link_libraries(skelfit-compare-fits PRIVATE skelfit_test_support
  nlohmann_json::nlohmann_json)
