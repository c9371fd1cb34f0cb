# maps/: multi-sequence maps (sequences, frames, correspondences, on-disk format).
# Filled by the maps issue; until then an interface target so the dependency chain
# (engine -> graph/hashing/maps -> features) is already the real one.
add_library(seqloc_maps INTERFACE)
target_link_libraries(seqloc_maps INTERFACE seqloc_features)
