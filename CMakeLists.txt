cmake_minimum_required(VERSION 3.18)
project(seqloc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SEQLOC_BUILD_TESTS "Build the unit tests" ON)
option(SEQLOC_WERROR "Treat warnings in seqloc code as errors" OFF)

# Sanitizer and fuzzing builds (scripts/sanitize.sh, scripts/fuzz.sh; clang 14): every target
# instrumented, e.g. -DSEQLOC_SANITIZE=address,undefined or thread; -DSEQLOC_FUZZ=ON adds the
# libFuzzer targets of fuzz/ (and coverage instrumentation of the libraries).
set(SEQLOC_SANITIZE "" CACHE STRING "Sanitizers for every target (address,undefined | thread)")
option(SEQLOC_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)
if(SEQLOC_SANITIZE)
  add_compile_options(-fsanitize=${SEQLOC_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SEQLOC_SANITIZE})
  if(SEQLOC_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()
if(SEQLOC_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Warnings apply to our targets only (third-party headers are included as SYSTEM).
add_library(seqloc_warnings INTERFACE)
target_compile_options(seqloc_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(SEQLOC_WERROR)
  target_compile_options(seqloc_warnings INTERFACE -Werror)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d flann highgui)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(benchmark REQUIRED)

include(GNUInstallDirs)
configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/seqloc/version.hpp @ONLY)

# One library per module; dependencies point one way:
# apps -> eval -> engine -> graph / hashing / maps -> features -> io; eval -> fabmap -> features;
# apps, ros, python -> runs (one run's results files, picture, bookkeeping) -> engine;
# apps -> mapping (maps by appearance) -> engine;
# api (the public C++ API) -> engine; python -> api, eval; synth (the synthetic world) -> features.
add_subdirectory(io)
add_subdirectory(features)
add_subdirectory(synth)
add_subdirectory(maps)
add_subdirectory(fabmap)
add_subdirectory(hashing)
add_subdirectory(graph)
add_subdirectory(engine)
add_subdirectory(runs)
add_subdirectory(mapping)
add_subdirectory(eval)
add_subdirectory(api)
add_subdirectory(python)
add_subdirectory(apps)
add_subdirectory(bench)
if(SEQLOC_FUZZ)
  add_subdirectory(fuzz)
endif()

if(SEQLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Optional ROS 1 parts (bag drives, seqloc_node; SEQLOC_ROS=AUTO|ON|OFF): built when Debian's
# ROS packages are found; last, as they add to the seqloc program and to the tests.
add_subdirectory(ros)
