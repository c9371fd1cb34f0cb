# synth/: the deterministic synthetic world - drives of one route rendered by day, at dusk,
# in rain (`seqloc synth`, the demo, tests) and synthetic similarity matrices (`synth matrix`).
# Not part of the data flow a Localizer needs.
file(GLOB SEQLOC_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(seqloc_synth ${SEQLOC_SYNTH_SOURCES})
target_link_libraries(seqloc_synth PUBLIC seqloc_features PRIVATE seqloc_warnings nlohmann_json::nlohmann_json)
