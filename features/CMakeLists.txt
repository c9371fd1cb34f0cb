# features/: images -> global descriptors, descriptor configs, distance kernels, the map's
# table of correspondences. Files in and out are io/'s.
# The glob keeps the module's file list in one place; CONFIGURE_DEPENDS re-globs on build.
file(GLOB SEQLOC_FEATURES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_features ${SEQLOC_FEATURES_SOURCES})
target_link_libraries(seqloc_features
  PUBLIC seqloc_io ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE Threads::Threads seqloc_warnings)
