# bench/: the benchmark suites (Google Benchmark; targets as ratios measured in the same run,
# machine stated, JSON) as their own program seqloc-bench, written beside seqloc (which
# forwards `seqloc bench ARGS` to it).
file(GLOB SEQLOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(seqloc-bench ${SEQLOC_BENCH_SOURCES})
target_link_libraries(seqloc-bench PRIVATE seqloc_eval seqloc_runs seqloc_engine seqloc_synth seqloc_features
                                           CLI11::CLI11 benchmark::benchmark yaml-cpp seqloc_warnings)
target_compile_definitions(seqloc-bench PRIVATE SEQLOC_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
                                               SEQLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(seqloc-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/apps)
