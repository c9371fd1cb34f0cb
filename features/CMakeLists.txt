# features/: images -> global descriptors, descriptor files, distance kernels.
# The glob keeps the module's file list in one place; CONFIGURE_DEPENDS re-globs on build.
file(GLOB SEQLOC_FEATURES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# zlib: CRC32 of files (features/checksum).
find_package(ZLIB REQUIRED)
add_library(seqloc_features ${SEQLOC_FEATURES_SOURCES})
target_include_directories(seqloc_features PUBLIC ${PROJECT_SOURCE_DIR}
                                                  ${PROJECT_SOURCE_DIR}/include
                                                  ${CMAKE_BINARY_DIR}/generated)
target_include_directories(seqloc_features SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(seqloc_features
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen
  PUBLIC yaml-cpp
  PRIVATE ZLIB::ZLIB Threads::Threads seqloc_warnings)
