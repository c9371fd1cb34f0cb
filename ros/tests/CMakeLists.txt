# Tests of the ROS 1 parts (built only with them). test_ros_bag needs no ROS master;
# test_ros_node starts one of its own (rosmaster --core on 127.0.0.1, a free port) and
# stops it, so it runs as one process (not per test) and one at a time.
find_package(GTest REQUIRED)
include(GoogleTest)

foreach(name test_ros_bag test_ros_queue test_ros_node)
  add_executable(${name} ${name}.cpp)
  if(name STREQUAL "test_ros_node")
    target_link_libraries(${name} PRIVATE seqloc_ros seqloc_runs seqloc_ros_deps GTest::gtest seqloc_warnings)  # own main()
  else()
    target_link_libraries(${name} PRIVATE seqloc_ros seqloc_ros_deps GTest::gtest_main seqloc_warnings)
  endif()
  target_compile_definitions(${name} PRIVATE
    SEQLOC_SHARED_DIR="${SEQLOC_SHARED_DIR}"
    SEQLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SEQLOC_BINARY="$<TARGET_FILE:seqloc>"
    SEQLOC_NODE_BINARY="$<TARGET_FILE:seqloc_node>"
    SEQLOC_ROS_PACKAGE_DIR="${PROJECT_BINARY_DIR}/ros")
  add_dependencies(${name} seqloc seqloc_node)
endforeach()

gtest_discover_tests(test_ros_bag DISCOVERY_TIMEOUT 60)
gtest_discover_tests(test_ros_queue DISCOVERY_TIMEOUT 60)
add_test(NAME ros_node COMMAND test_ros_node)
set_tests_properties(ros_node PROPERTIES RESOURCE_LOCK ros_master TIMEOUT 600)
