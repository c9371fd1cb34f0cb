# engine/: the Localizer composing features, maps, hashing and graph. Filled by the
# localizer issue.
add_library(seqloc_engine INTERFACE)
target_link_libraries(seqloc_engine INTERFACE seqloc_maps seqloc_hashing seqloc_graph)
