# runs/: one run of the Localizer over a query stream, as `seqloc localize`, seqloc_node and
# the Python package make it: its results files (the results CSV written and read, a contract
# other tools parse), its bounded picture (`--picture`) and its bookkeeping in bounded memory
# (OnlineRun: rows and the final path as they come, failed frames, streaming time quantiles).
# Above the engine (it uses the Localizer's answers), below apps, ros and python.
file(GLOB SEQLOC_RUNS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_runs ${SEQLOC_RUNS_SOURCES})
target_link_libraries(seqloc_runs PUBLIC seqloc_engine PRIVATE seqloc_warnings)
