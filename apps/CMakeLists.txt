# apps/: the thin `seqloc` command line. Each subcommand lives in its own cmd_*.cpp.
file(GLOB SEQLOC_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(seqloc ${SEQLOC_APP_SOURCES})
target_link_libraries(seqloc PRIVATE seqloc_eval seqloc_runs seqloc_mapping seqloc_engine seqloc_synth seqloc_features CLI11::CLI11
                                     yaml-cpp seqloc_warnings)
# `seqloc bench` runs seqloc-bench (bench/), built with it.
add_dependencies(seqloc seqloc-bench)
target_compile_definitions(seqloc PRIVATE SEQLOC_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
                                         SEQLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
