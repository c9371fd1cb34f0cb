# hashing/: candidate indices over a whole map for relocalization, behind one interface
# (exact scan now; hashed indices come with the relocalization issue).
file(GLOB SEQLOC_HASHING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_hashing ${SEQLOC_HASHING_SOURCES})
target_link_libraries(seqloc_hashing PUBLIC seqloc_features PRIVATE seqloc_warnings)
