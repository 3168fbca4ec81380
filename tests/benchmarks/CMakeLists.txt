# Benchmarks (Google Benchmark). Not part of the test suite: run them by hand, e.g.
#   build/bin/skelfit_benchmarks --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
find_package(benchmark REQUIRED)
file(GLOB SKELFIT_BENCHMARK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(skelfit_benchmarks ${SKELFIT_BENCHMARK_SOURCES})
target_link_libraries(skelfit_benchmarks PRIVATE skelfit_test_support skelfit_solver
  benchmark::benchmark)
# The studio's theta-slider recomputation (its partition record) lives in the app library.
if(TARGET skelfit_app)
  target_link_libraries(skelfit_benchmarks PRIVATE skelfit_app)
  target_compile_definitions(skelfit_benchmarks PRIVATE SKELFIT_BENCHMARKS_HAVE_APP=1)
endif()
if(TARGET skelfit_envelope)
  target_link_libraries(skelfit_benchmarks PRIVATE skelfit_envelope)
endif()
# One quick smoke run, so that the harness keeps building and running.
add_test(NAME benchmark.smoke COMMAND skelfit_benchmarks --benchmark_filter=CliqueRecompute
  --benchmark_min_time=0.01)
set_tests_properties(benchmark.smoke PROPERTIES LABELS benchmark)
