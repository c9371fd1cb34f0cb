# hashing/: candidate indices over a whole map (exact scan, multi-probe LSH, ...).
# Filled by the relocalization issue.
add_library(seqloc_hashing INTERFACE)
target_link_libraries(seqloc_hashing INTERFACE seqloc_features)
