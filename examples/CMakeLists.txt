# The examples, built against an installed seqloc (cmake --install, then
# cmake -S examples -B B -DCMAKE_PREFIX_PATH=PREFIX); tests/ builds and runs them so.
cmake_minimum_required(VERSION 3.18)
project(seqloc_examples LANGUAGES CXX)
find_package(seqloc 0.1 REQUIRED)
add_executable(localize_codes localize_codes.cpp)
target_link_libraries(localize_codes PRIVATE seqloc::seqloc)
