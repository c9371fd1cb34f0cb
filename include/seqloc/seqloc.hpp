#pragma once
// seqloc: life-long visual place recognition on multi-sequence maps. The public C++ API,
// namespace seqloc::api (everything else of the engine is internal and not installed):
//   Config / load_config   the Localizer's settings, a plain struct; YAML beside it
//   Map                    load, build from drives or from descriptor arrays, save
//   Localizer              one descriptor or image in, one Answer out; reset, finish
//   seqloc::Error          every error ("<file or field>: <problem>")
// find_package(seqloc) + target_link_libraries(app PRIVATE seqloc::seqloc).
#include "seqloc/config.hpp"
#include "seqloc/config_yaml.hpp"
#include "seqloc/error.hpp"
#include "seqloc/localizer.hpp"
#include "seqloc/map.hpp"
#include "seqloc/version.hpp"
