# fabmap/: FAB-MAP 2.0 (Cummins and Newman) on bags of words of local features, with paper
# 002's colour-constant stack and image grouping: Chow-Liu tree, inference with an inverted
# index, the model file.
file(GLOB SEQLOC_FABMAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_fabmap ${SEQLOC_FABMAP_SOURCES})
find_package(Boost 1.74 REQUIRED)

target_link_libraries(seqloc_fabmap PUBLIC seqloc_features
                                    PRIVATE Boost::headers Threads::Threads seqloc_warnings)
