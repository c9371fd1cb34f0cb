#pragma once
// The parsers of a map folder's files (map_io.hpp describes the format), apart from the
// file access around them, so that bytes already in memory can be parsed as well: the fuzz
// targets feed them directly (a whole load_map per input is 100x slower). Internal to maps/.
#include <string>
#include <utility>
#include <vector>

#include "io/csv.hpp"
#include "maps/manifest.hpp"
#include "maps/map.hpp"

namespace seqloc::map_parse {

// <seq>.frames.csv of the manifest's sequence `ms`: fills parts' indices, timestamps,
// positions and sources (checked against the manifest's frame count and source kind).
void parse_frames(CsvReader& csv, const manifest::ManifestSequence& ms, SequenceParts& parts);

// correspondences.csv: the pairs, with sequence names and frames checked against `m`.
std::vector<Correspondence> parse_correspondences(CsvReader& csv, const manifest::Manifest& m);

}  // namespace seqloc::map_parse
