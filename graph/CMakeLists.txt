# graph/: the lazy data-association graph and its online search. Filled by the
# localizer issue; knows cost sources, never images.
add_library(seqloc_graph INTERFACE)
target_link_libraries(seqloc_graph INTERFACE seqloc_features)
