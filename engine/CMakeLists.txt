# engine/: the Localizer composing features, maps, hashing and graph; query streams;
# results files; correspondences from appearance. No evaluation, FAB-MAP or benchmarks
# (eval/, fabmap/, apps/).
file(GLOB SEQLOC_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_engine ${SEQLOC_ENGINE_SOURCES})
target_link_libraries(seqloc_engine PUBLIC seqloc_maps seqloc_hashing seqloc_graph
                                    PRIVATE seqloc_warnings)
