# io/: the base of every module: the shared errors and the descriptor matrix, files in and
# out (.npy, CSV, text matrices, atomic writes, CRC32 checksums), image lists and the one
# image decoder, the strict YAML field readers and the one parallel loop. Knows no descriptor
# method, map or search.
file(GLOB SEQLOC_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# zlib: CRC32 of files (io/checksum).
find_package(ZLIB REQUIRED)
add_library(seqloc_io ${SEQLOC_IO_SOURCES})
target_include_directories(seqloc_io PUBLIC ${PROJECT_SOURCE_DIR}
                                            ${PROJECT_SOURCE_DIR}/include
                                            ${CMAKE_BINARY_DIR}/generated)
target_include_directories(seqloc_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(seqloc_io
  PUBLIC opencv_core opencv_imgcodecs opencv_videoio yaml-cpp
  PRIVATE ZLIB::ZLIB Threads::Threads seqloc_warnings)
