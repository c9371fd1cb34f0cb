# engine/: the Localizer (and its config) composing features, maps, hashing and graph, and
# the query streams it reads. Nothing else: a run's files and picture are in runs/, maps by
# appearance in mapping/, evaluation, FAB-MAP and benchmarks in eval/, fabmap/, bench/.
file(GLOB SEQLOC_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_engine ${SEQLOC_ENGINE_SOURCES})
target_link_libraries(seqloc_engine PUBLIC seqloc_maps seqloc_hashing seqloc_graph
                                    PRIVATE seqloc_warnings)
