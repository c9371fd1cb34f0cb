# eval/: the evaluation harness behind `seqloc eval` and `seqloc calibrate`, and the Python
# package's seqloc.evaluate: ground truth, metrics, the baselines (fi, ablem, seqslam), the
# searches run over a whole drive, reports, robustness streams, calibration of m, FAB-MAP in
# the harness. Uses the engine; the engine knows nothing of it.
file(GLOB SEQLOC_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_eval ${SEQLOC_EVAL_SOURCES})
target_link_libraries(seqloc_eval PUBLIC seqloc_engine seqloc_fabmap nlohmann_json::nlohmann_json
                                   PRIVATE seqloc_warnings)
