# api/: the public C++ API (include/seqloc/*.hpp, namespace seqloc::api) over the engine.
# seqloc_api: the facade's objects, linked by the installed shared library libseqloc.so
# (target seqloc::seqloc), the Python module and the tests. The engine's static libraries are
# linked into libseqloc.so privately: an installed user needs only the public headers.
file(GLOB SEQLOC_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_api OBJECT ${SEQLOC_API_SOURCES})
target_include_directories(seqloc_api PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(seqloc_api PUBLIC seqloc_engine PRIVATE seqloc_warnings)

add_library(seqloc_library SHARED $<TARGET_OBJECTS:seqloc_api>)
add_library(seqloc::seqloc ALIAS seqloc_library)
set_target_properties(seqloc_library PROPERTIES OUTPUT_NAME seqloc EXPORT_NAME seqloc
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(seqloc_library PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(seqloc_library PRIVATE seqloc_engine)
target_compile_features(seqloc_library PUBLIC cxx_std_17)

include(CMakePackageConfigHelpers)
install(TARGETS seqloc_library EXPORT seqlocTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(FILES ${PROJECT_SOURCE_DIR}/include/seqloc/seqloc.hpp
              ${PROJECT_SOURCE_DIR}/include/seqloc/config.hpp
              ${PROJECT_SOURCE_DIR}/include/seqloc/config_yaml.hpp
              ${PROJECT_SOURCE_DIR}/include/seqloc/error.hpp
              ${PROJECT_SOURCE_DIR}/include/seqloc/localizer.hpp
              ${PROJECT_SOURCE_DIR}/include/seqloc/map.hpp
              ${CMAKE_BINARY_DIR}/generated/seqloc/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seqloc COMPONENT dev)
set(SEQLOC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/seqloc)
install(EXPORT seqlocTargets NAMESPACE seqloc:: DESTINATION ${SEQLOC_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/seqlocConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/seqlocConfig.cmake
                              INSTALL_DESTINATION ${SEQLOC_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/seqlocConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/seqlocConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/seqlocConfigVersion.cmake
        DESTINATION ${SEQLOC_CMAKE_DIR} COMPONENT dev)
