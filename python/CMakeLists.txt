# python/: the Python package `seqloc` (pybind11, Debian's pybind11-dev) for Debian's
# /usr/bin/python3. Built into BUILD/python/seqloc/ (the module _seqloc beside
# __init__.py, __init__.pyi and py.typed; tests put BUILD/python on PYTHONPATH); installed by
# `cmake --install BUILD --component python` into PREFIX/lib/python3.X/dist-packages
# (/usr/local/lib/python3.X/dist-packages is on Debian's sys.path), which scripts/setup.sh runs.
set(SEQLOC_PYTHON /usr/bin/python3 CACHE FILEPATH "Python (Debian's, with numpy) for the package and tests")
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE ${SEQLOC_PYTHON})
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found (apt-get install pybind11-dev): no Python package")
  return()
endif()
set(SEQLOC_HAVE_PYTHON ON PARENT_SCOPE)

set(pkg ${CMAKE_BINARY_DIR}/python/seqloc)
# NO_EXTRAS: without pybind11's link-time optimisation, whose serial LTO link alone took 13 s
# of every build (CI builds from scratch); the bindings are glue around libseqloc's calls.
pybind11_add_module(seqloc_python MODULE NO_EXTRAS bindings.cpp)
set_target_properties(seqloc_python PROPERTIES OUTPUT_NAME _seqloc LIBRARY_OUTPUT_DIRECTORY ${pkg})
target_link_libraries(seqloc_python PRIVATE seqloc_api seqloc_eval seqloc_runs seqloc_warnings)
foreach(f __init__.py __init__.pyi py.typed)
  configure_file(seqloc/${f} ${pkg}/${f} COPYONLY)
endforeach()

execute_process(COMMAND ${SEQLOC_PYTHON} -c "import sys; print(f'python{sys.version_info[0]}.{sys.version_info[1]}')"
                OUTPUT_VARIABLE py_version OUTPUT_STRIP_TRAILING_WHITESPACE)
set(SEQLOC_PYTHON_INSTALL_DIR lib/${py_version}/dist-packages CACHE STRING
    "Where (under the prefix) `cmake --install --component python` puts the package")
install(TARGETS seqloc_python LIBRARY DESTINATION ${SEQLOC_PYTHON_INSTALL_DIR}/seqloc COMPONENT python)
install(FILES seqloc/__init__.py seqloc/__init__.pyi seqloc/py.typed
        DESTINATION ${SEQLOC_PYTHON_INSTALL_DIR}/seqloc COMPONENT python)
