# ctest install_example: `cmake --install` of the build into a temporary prefix, the
# examples configured against it with find_package(seqloc), built and run.
#   cmake -DBUILD=... -DSOURCE=... -DWORK=... -P test_install.cmake
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix --component dev)
if(NOT EXISTS ${WORK}/prefix/include/seqloc/seqloc.hpp)
  message(FATAL_ERROR "no seqloc/seqloc.hpp under ${WORK}/prefix/include")
endif()
# Only the public headers are installed (no engine internals).
file(GLOB_RECURSE headers RELATIVE ${WORK}/prefix/include ${WORK}/prefix/include/*)
message(STATUS "installed headers: ${headers}")
foreach(h ${headers})
  if(NOT h MATCHES "^seqloc/[a-z_]+\\.hpp$")
    message(FATAL_ERROR "an internal header was installed: ${h}")
  endif()
endforeach()
run(${CMAKE_COMMAND} -S ${SOURCE}/examples -B ${WORK}/build -DCMAKE_PREFIX_PATH=${WORK}/prefix
    -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/localize_codes)
