# maps/: multi-sequence maps (sequences, frames, correspondences, topology, on-disk format,
# building from recorded drives). The glob keeps the module's file list in one place.
file(GLOB SEQLOC_MAPS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_maps ${SEQLOC_MAPS_SOURCES})

# Boost.Graph's CSR graph and connected_components are header-only; zlib gives CRC32 for
# the manifest's checksums. FLANN's exact kd-tree (the second spatial index, see
# correspondences.hpp) is used header-only: flann.pc would pull in HDF5 and MPI, so only
# its headers and liblz4 (which its serialisation code references) are used.
find_package(Boost 1.74 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)

target_include_directories(seqloc_maps SYSTEM PRIVATE ${FLANN_INCLUDE_DIR})
target_link_libraries(seqloc_maps
  PUBLIC seqloc_features Boost::headers
  PRIVATE ZLIB::ZLIB PkgConfig::LZ4 Threads::Threads seqloc_warnings)
