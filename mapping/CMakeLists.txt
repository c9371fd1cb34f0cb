# mapping/: maps built by appearance: correspondences M(j, t) between a map's sequences found
# by localizing one drive against another with the graph search (`seqloc map link`, for drives
# without positions). Above the engine (it runs the search); maps/ builds by positions below it.
file(GLOB SEQLOC_MAPPING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_mapping ${SEQLOC_MAPPING_SOURCES})
target_link_libraries(seqloc_mapping PUBLIC seqloc_engine PRIVATE seqloc_warnings)
