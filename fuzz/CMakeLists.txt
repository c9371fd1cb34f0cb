# fuzz/: libFuzzer targets (clang, -DSEQLOC_FUZZ=ON) for every reader of outside bytes;
# scripts/fuzz.sh builds the seed corpora and runs each for a fixed number of executions.
set(SEQLOC_FUZZ_TARGETS npy text_matrix text_descriptor pose_csv truth_csv config fabmap_model
    image)
foreach(name ${SEQLOC_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE seqloc_eval seqloc_features seqloc_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
set(map_kinds manifest frames_csv correspondences_csv)
set(index 0)
foreach(kind ${map_kinds})
  add_executable(fuzz_map_${kind} fuzz_map.cpp)
  target_compile_definitions(fuzz_map_${kind} PRIVATE FUZZ_MAP_FILE=${index})
  target_link_libraries(fuzz_map_${kind} PRIVATE seqloc_eval seqloc_features seqloc_warnings)
  target_link_options(fuzz_map_${kind} PRIVATE -fsanitize=fuzzer)
  math(EXPR index "${index} + 1")
endforeach()
