# Fuzzing of the core readers (C3D, TRC, template, marker set, project, BVH, Vicon subject).
#
# Each harness fuzz_<reader>.cpp defines LLVMFuzzerTestOneInput. In every build it is linked with
# replay_main.cpp into skelfit-fuzz-replay-<reader>, and the ctest fuzz.replay.<reader> (label
# unit) replays its seed corpus through it: the committed folder corpus/<reader> (small seeds and
# every input that ever crashed a harness) and the seed files of tests/data or resources. With
# -DSKELFIT_BUILD_FUZZERS=ON (scripts/fuzz.sh: clang, ASan + UBSan) the harnesses are also
# linked with libFuzzer into skelfit-fuzz-<reader>.
option(SKELFIT_BUILD_FUZZERS "Build the libFuzzer harnesses (clang, -fsanitize=fuzzer)" OFF)

set(SKELFIT_FUZZ_CORPUS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
# Seeds per harness beside its committed corpus: folders of tests/data and resources.
set(SKELFIT_FUZZ_SEEDS_c3d ${SKELFIT_TEST_DATA_DIR}/c3d ${CMAKE_SOURCE_DIR}/resources/demo/gym.c3d)
set(SKELFIT_FUZZ_SEEDS_trc ${SKELFIT_TEST_DATA_DIR}/trc)
set(SKELFIT_FUZZ_SEEDS_template ${CMAKE_SOURCE_DIR}/resources/templates)
set(SKELFIT_FUZZ_SEEDS_markerset ${CMAKE_SOURCE_DIR}/resources/markersets)
set(SKELFIT_FUZZ_SEEDS_project "")
set(SKELFIT_FUZZ_SEEDS_bvh "")
set(SKELFIT_FUZZ_SEEDS_vsk ${SKELFIT_TEST_DATA_DIR}/vicon/Nick01.vsk ${SKELFIT_TEST_DATA_DIR}/vicon/Test.vsk)

foreach(reader c3d trc template markerset project bvh vsk)
  set(harness ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${reader}.cpp)
  add_executable(skelfit-fuzz-replay-${reader} ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp
    ${harness})
  target_link_libraries(skelfit-fuzz-replay-${reader} PRIVATE skelfit_core)
  add_test(NAME fuzz.replay.${reader}
    COMMAND skelfit-fuzz-replay-${reader} ${SKELFIT_FUZZ_CORPUS_DIR}/${reader}
      ${SKELFIT_FUZZ_SEEDS_${reader}})
  set_tests_properties(fuzz.replay.${reader} PROPERTIES LABELS unit TIMEOUT 300)
  if(SKELFIT_BUILD_FUZZERS)
    add_executable(skelfit-fuzz-${reader} ${harness})
    target_compile_options(skelfit-fuzz-${reader} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(skelfit-fuzz-${reader} PRIVATE skelfit_core)
    target_link_options(skelfit-fuzz-${reader} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
