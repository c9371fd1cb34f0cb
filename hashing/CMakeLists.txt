# hashing/: candidate indices over a whole map for relocalization, behind one interface
# (exact scan, multi-probe LSH, kd-trees; and, when hiredis is found, the LSH tables in a
# Redis Cluster: hashing/redis/; and, when FAISS is found, FAISS indices: faiss_index.cpp).
file(GLOB SEQLOC_HASHING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SEQLOC_HASHING_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/faiss_index.cpp)
add_library(seqloc_hashing ${SEQLOC_HASHING_SOURCES})
target_link_libraries(seqloc_hashing PUBLIC seqloc_features PRIVATE seqloc_warnings)

# FAISS (Debian's libfaiss-dev: a static library with OpenMP and BLAS) behind "faiss:"; without
# it the core builds as before and the factory refuses "faiss:" saying why.
option(SEQLOC_WITH_FAISS "Build the FAISS candidate index when FAISS is found" ON)
if(SEQLOC_WITH_FAISS)
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    find_package(faiss CONFIG QUIET)
  endif()
endif()
if(TARGET faiss)
  message(STATUS "seqloc: FAISS found, building the faiss: candidate index")
  target_sources(seqloc_hashing PRIVATE faiss_index.cpp)
  target_link_libraries(seqloc_hashing PRIVATE faiss OpenMP::OpenMP_CXX)
  target_compile_definitions(seqloc_hashing PUBLIC SEQLOC_HAVE_FAISS=1)
else()
  message(STATUS "seqloc: FAISS not found (libfaiss-dev) or SEQLOC_WITH_FAISS off: no faiss: index")
endif()

# The Redis parts are optional: without Debian's libhiredis-dev the core builds as before
# and the factory refuses "redis:" saying why.
option(SEQLOC_WITH_REDIS "Build the Redis Cluster index when hiredis is found" ON)
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND AND SEQLOC_WITH_REDIS)
  pkg_check_modules(HIREDIS QUIET IMPORTED_TARGET hiredis)
endif()
if(HIREDIS_FOUND)
  message(STATUS "seqloc: hiredis ${HIREDIS_VERSION} found, building the Redis Cluster index")
  # The small cluster client on hiredis (slots, redirects, fail-over).
  add_library(seqloc_redis redis/cluster.cpp)
  target_link_libraries(seqloc_redis PUBLIC seqloc_features PkgConfig::HIREDIS
                                     PRIVATE seqloc_warnings)
  target_sources(seqloc_hashing PRIVATE redis/index.cpp redis/publish.cpp)
  target_link_libraries(seqloc_hashing PUBLIC seqloc_redis)
  target_compile_definitions(seqloc_hashing PUBLIC SEQLOC_HAVE_REDIS=1)
else()
  message(STATUS "seqloc: hiredis not found (libhiredis-dev) or SEQLOC_WITH_REDIS off: no Redis Cluster index")
endif()
