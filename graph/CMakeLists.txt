# graph/: the lazy data-association graph and its online search, the exact DP search
# (ceiling and test oracle), cost sources. Knows cost sources and layouts, never images.
file(GLOB SEQLOC_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_graph ${SEQLOC_GRAPH_SOURCES})
target_link_libraries(seqloc_graph PUBLIC seqloc_features PRIVATE seqloc_warnings)
