find_package(GTest REQUIRED)
include(GoogleTest)
find_package(Python3 COMPONENTS Interpreter)

# Python fixtures are made with Debian's interpreter (it has python3-numpy), never the
# first python3 on PATH, which may not see Debian's packages.
set(SEQLOC_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, for test fixtures")
set(SEQLOC_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared CACHE PATH "The shared/ folder with real data")
set(SEQLOC_FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/fixtures)

# Tests in tiers (ctest labels): `unit` - the modules' own tests, quick (ctest -L unit: about a
# minute on 2 cores); `integration` - the command line, real data in ../shared, the Redis
# Cluster, the results page, the installed package and the Python package (minutes). CI runs
# both (plain ctest). Programs not listed here are unit tests.
set(SEQLOC_INTEGRATION_TESTS
    test_bench_scaling test_cli test_eval_cli test_eval_real_data test_eval_robust_cli
    test_fabmap test_fabmap_real_data test_hostile_inputs test_localize_robust test_map_cli
    test_map_real_data test_real_data_confidence test_real_data_features test_real_data_graph
    test_real_data_float16 test_real_data_speeds test_redis_cluster test_results_script test_synth)

# One executable per test file, each a small program of its own.
file(GLOB SEQLOC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SEQLOC_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  # The maps/ tests need maps/ only (a sanitizer build of them compiles two modules).
  if(name MATCHES "^test_(map_(io|build|model|concurrency)|parallel)$")
    set(modules seqloc_maps)
  elseif(name STREQUAL "test_api")
    set(modules seqloc_api seqloc_engine)
  else()
    set(modules seqloc_eval seqloc_runs seqloc_synth)
  endif()
  target_link_libraries(${name} PRIVATE ${modules} seqloc_features GTest::gtest_main
                                        GTest::gmock seqloc_warnings)
  target_compile_definitions(${name} PRIVATE
    SEQLOC_SHARED_DIR="${SEQLOC_SHARED_DIR}"
    SEQLOC_FIXTURE_DIR="${SEQLOC_FIXTURE_DIR}"
    SEQLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SEQLOC_BINARY="$<TARGET_FILE:seqloc>")
  # The Redis Cluster tests start clusters of their own on free ports: one at a time.
  set(lock "")
  if(name STREQUAL "test_redis_cluster")
    set(lock RESOURCE_LOCK redis_cluster)
  endif()
  set(tier unit)
  if(name IN_LIST SEQLOC_INTEGRATION_TESTS)
    set(tier integration)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES FIXTURES_REQUIRED seqloc_fixtures LABELS ${tier} ${lock})
endforeach()

# Fixture files (e.g. .npy written by NumPy) made once before the tests run.
add_test(NAME make_fixtures
         COMMAND ${SEQLOC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/make_fixtures.py
                 ${SEQLOC_FIXTURE_DIR})
set_tests_properties(make_fixtures PROPERTIES FIXTURES_SETUP seqloc_fixtures LABELS unit)

# Concurrent `map add` pairs and loads during a write loop, through the command line (a short
# run; `scripts/map_concurrency.sh 100 1000` is the full one).
add_test(NAME map_concurrency_cli
         COMMAND ${CMAKE_COMMAND} -E env SEQLOC=$<TARGET_FILE:seqloc>
                 ${PROJECT_SOURCE_DIR}/scripts/map_concurrency.sh 3 30)

# The installed package: cmake --install into a prefix in the build folder, examples/ built
# against it with find_package(seqloc) and run.
add_test(NAME install_example
         COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_BINARY_DIR}/install-test -P ${PROJECT_SOURCE_DIR}/cmake/test_install.cmake)

# The Python package's pytest tests (python/tests) on the package built in BUILD/python, with
# Debian's interpreter; they call the CLI for the answers they compare with.
if(TARGET seqloc_python)
  add_test(NAME python_tests
           COMMAND ${SEQLOC_PYTHON} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_tests PROPERTIES ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SEQLOC_BINARY=$<TARGET_FILE:seqloc>;SEQLOC_SOURCE_DIR=${PROJECT_SOURCE_DIR};SEQLOC_SHARED_DIR=${SEQLOC_SHARED_DIR}")
endif()

set_tests_properties(map_concurrency_cli install_example PROPERTIES LABELS integration)
if(TARGET seqloc_python)
  set_tests_properties(python_tests PROPERTIES LABELS integration)
endif()
