// The Localizer end to end on synthetic drives rendered in memory: a two-sequence map
// (day, dusk) with correspondences from positions, a rain query; and its config.
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <fstream>

#include "engine/localizer.hpp"
#include "engine/localizer_config.hpp"
#include "io/error.hpp"
#include "synth/synth.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kDefaultConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

struct Drive {
  DescriptorMatrix codes;
  std::vector<SynthFrame> frames;
};

Drive render_drive(const SynthOptions& opt, std::size_t traversal, const Describer& d) {
  Drive drive;
  drive.frames = plan_synth_traversal(opt, traversal);
  drive.codes = DescriptorMatrix::binary(drive.frames.size(), d.dims());
  for (std::size_t i = 0; i < drive.frames.size(); ++i)
    d.describe(render_synth_frame(opt.seed, drive.frames[i].shot,
                                  opt.traversals[traversal].condition, opt.image_size),
               drive.codes, i);
  return drive;
}

Sequence make_sequence(const std::string& name, Drive& drive) {
  SequenceParts parts;
  parts.name = name;
  parts.condition = name;
  for (const auto& f : drive.frames) parts.positions.push_back(Position{f.x, f.y});
  parts.descriptors = std::move(drive.codes);
  return Sequence(std::move(parts));
}

TEST(LocalizerConfig, ShippedDefaultLoadsAndMatchesTheSearchDefaults) {
  const LocalizerConfig c = load_localizer_config(kDefaultConfig);
  const SearchConfig d = default_search_config();
  EXPECT_EQ(c.search.non_match_cost, d.non_match_cost);
  EXPECT_EQ(c.search.transition_penalty, d.transition_penalty);
  EXPECT_EQ(c.search.expansion_rate, d.expansion_rate);
  EXPECT_EQ(c.search.max_nodes, d.max_nodes);
  EXPECT_EQ(c.search.relocalization_interval, d.relocalization_interval);
  EXPECT_EQ(c.search.normalisation, CostNormalisation::LocalContrast);
  EXPECT_EQ(c.candidate_index, "auto");
  EXPECT_EQ(c.candidate_index, LocalizerConfig{}.candidate_index);
  EXPECT_EQ(c.search.relocalization_confidence, d.relocalization_confidence);
  EXPECT_EQ(c.search.speeds.size(), d.speeds.size());
  EXPECT_EQ(c.search.off_map_margin, d.off_map_margin);
  EXPECT_EQ(c.search.relocalization_trace, d.relocalization_trace);
  EXPECT_EQ(c.search.background_frames, d.background_frames);
}

TEST(LocalizerConfig, BadKeysAreErrorsNamingFileAndKey) {
  test::TempDir dir;
  std::ifstream in(kDefaultConfig);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto expect = [&](const std::string& changed, const std::string& needle) {
    const std::string p = dir.file("c.yaml");
    std::ofstream(p) << changed;
    try {
      load_localizer_config(p);
      FAIL() << "expected an error with " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  const std::string kSpeeds = "  speeds: [1/4, 1/3, 1/2, 2/3, 4/5, 1, 5/4, 3/2, 2, 3, 4]\n";
  expect(replace("  decay: 0.98\n", "  decay: 0.98\n  speed: 3\n"), "unknown key 'speed'");
  expect(replace("  decay: 0.98\n", ""), "missing key 'decay'");
  expect(replace(kSpeeds, "  speeds: [1/2, 2]\n"), "must contain 1");
  expect(replace(kSpeeds, "  speeds: [1, fast]\n"), "speed 'fast'");
  expect(replace(kSpeeds, "  speeds: 1\n"), "expected a list of speeds");
  expect(replace("  off_map_margin: 5.0\n", "  off_map_margin: .nan\n"), "off_map_margin");
  expect(replace("  decay: 0.98\n", "  decay: 1.5\n"), "decay");
  expect(replace("  normalisation: local_contrast\n", "  normalisation: zscore\n"), "zscore");
  expect(replace("  candidate_index: auto\n", "  candidate_index: magic\n"), "magic");
  expect(replace("  contrast_leave_one_out: false\n", "  contrast_leave_one_out: maybe\n"),
         "localizer.contrast_leave_one_out: expected true or false");
  expect(replace("  contrast_leave_one_out: false\n", ""), "missing key 'contrast_leave_one_out'");
  expect(replace("  relocalization_confidence: 0.9\n", "  relocalization_confidence: 2\n"),
         "relocalization_confidence must be in [0, 1]");
  // The gate with the off-map decision needs the background sample (its trigger), and with
  // one it loads.
  expect(replace("  background_frames: 64\n", "  background_frames: 0\n"),
         "relocalization_confidence must be 0 when off_map_margin is above 0 and "
         "background_frames is 0");
  {
    std::string t = replace("  background_frames: 64\n", "  background_frames: 16\n");
    const std::string p = dir.file("gate.yaml");
    std::ofstream(p) << t;
    const LocalizerConfig c = load_localizer_config(p);
    EXPECT_EQ(c.search.off_map_margin, 5.0f);
    EXPECT_EQ(c.search.background_frames, 16u);
    EXPECT_EQ(c.search.relocalization_confidence, 0.9f);
  }
  expect(replace("  max_nodes: 256\n", "  max_nodes: lots\n"), "max_nodes");
  expect(replace("  relocalization_trace: 32\n", "  relocalization_trace: 1000\n"),
         "relocalization_trace must be at most 256");
  expect(replace("  speed_entry_cost: 3.0\n", "  speed_entry_cost: -1\n"), "speed_entry_cost");
  expect(replace("  speed_entry_cost: 3.0\n", ""), "missing key 'speed_entry_cost'");
  expect(text + "\nextras: {}\n", "unknown section 'extras'");
}

TEST(Localizer, RainQueryOnADayAndDuskMapEndToEnd) {
  SynthOptions opt;
  opt.seed = 5;
  opt.route_length_m = 600;
  for (const char* name : {"day", "dusk", "rain"})
    opt.traversals.push_back(synth_traversal(name, name));
  const LocalizerConfig cfg = load_localizer_config(kDefaultConfig);
  const Describer d(cfg.descriptor);
  Drive day = render_drive(opt, 0, d), dusk = render_drive(opt, 1, d),
        night = render_drive(opt, 2, d);  // "night" = the rain query
  // Ground truth: the map frame nearest to each night frame (positions), within 10 m.
  std::vector<Position> day_pos, dusk_pos;
  for (const auto& f : day.frames) day_pos.push_back({f.x, f.y});
  for (const auto& f : dusk.frames) dusk_pos.push_back({f.x, f.y});
  Map map(d.spec(), PositionFrame{PositionKind::Metric, 0, 0});
  map.add_sequence(make_sequence("day", day));
  map.add_sequence(make_sequence("dusk", dusk));
  // Correspondences: each day frame with the nearest dusk frame within 5 m.
  std::vector<Correspondence> links;
  for (std::uint32_t j = 0; j < day_pos.size(); ++j) {
    double best = 5.0;
    std::int64_t arg = -1;
    for (std::uint32_t k = 0; k < dusk_pos.size(); ++k) {
      const double dist = std::hypot(day_pos[j].x - dusk_pos[k].x, day_pos[j].y - dusk_pos[k].y);
      if (dist < best) best = dist, arg = k;
    }
    if (arg >= 0) links.push_back({{0, j}, {1, static_cast<std::uint32_t>(arg)}});
  }
  map.add_correspondences(links);
  // The search reads the map's own correspondence table: the same table, not a copy, and
  // the same M(j, t) as the map's own pairs.
  {
    const MapLayout layout(map);
    EXPECT_EQ(&layout.links(), &map.links());
    std::size_t seen = 0;
    for (std::uint32_t t = 0; t < 2; ++t)
      for (std::uint32_t j = 0; j < layout.sequence_length(t); ++j)
        for (FrameId c : layout.correspondences(t, j)) {
          const FrameRef r = layout.ref(c);
          EXPECT_NE(r.sequence, t);
          const Correspondence pair = t == 0 ? Correspondence{{0, j}, r} : Correspondence{r, {1, j}};
          EXPECT_NE(std::find(links.begin(), links.end(), pair), links.end()) << t << " " << j;
          ++seen;
        }
    EXPECT_EQ(seen, 2 * map.correspondence_count());
    EXPECT_GT(seen, 0u);
  }
  Localizer loc(map, cfg);
  std::size_t correct = 0;
  for (std::size_t q = 0; q < night.frames.size(); ++q) {
    const LocalizeResult r = loc.localize(night.codes, q);
    EXPECT_EQ(r.query, q);
    if (!r.matched) continue;
    const Position p = map.sequence(r.match.sequence).position(r.match.frame);
    correct += std::hypot(p.x - night.frames[q].x, p.y - night.frames[q].y) <= 10.0;
  }
  const double acc = static_cast<double>(correct) / static_cast<double>(night.frames.size());
  std::printf("synthetic rain query on day+dusk map: %.3f within 10 m (%zu queries)\n", acc,
              night.frames.size());
  EXPECT_GT(acc, 0.85);
  const auto path = loc.finish();
  EXPECT_EQ(path.size(), night.frames.size());
}

TEST(Localizer, RefusesAMapOfAnotherDescriptor) {
  DescriptorConfig other;
  other.ldb_selection = full_ldb_selection();
  const Describer d(other);
  Map map(d.spec());
  SequenceParts parts;
  parts.name = "s";
  parts.descriptors = DescriptorMatrix::binary(10, d.dims());
  map.add_sequence(Sequence(std::move(parts)));
  const LocalizerConfig cfg = load_localizer_config(kDefaultConfig);
  try {
    Localizer loc(map, cfg);
    FAIL() << "expected a descriptor mismatch";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dims differs"), std::string::npos) << e.what();
  }
}

TEST(Localizer, RunsOnAPrecomputedSimilarityMatrix) {
  // 60 queries x 300 references, the similarity high on a diagonal from reference 100.
  std::vector<float> sim(60 * 300);
  for (std::size_t q = 0; q < 60; ++q)
    for (std::size_t j = 0; j < 300; ++j)
      sim[q * 300 + j] = 0.3f + 0.1f * static_cast<float>((q * 7 + j * 13) % 10) / 10.f +
                         (j == 100 + q ? 0.5f : 0.0f);
  LocalizerConfig cfg = load_localizer_config(kDefaultConfig);
  Localizer loc(MatrixCosts(60, 300, sim, MatrixCosts::Values::Similarity), cfg);
  for (std::size_t q = 0; q < 60; ++q) {
    const LocalizeResult r = loc.localize_next_row();
    ASSERT_TRUE(r.matched) << q;
    EXPECT_EQ(r.match.frame, 100 + q) << q;
  }
  EXPECT_THROW(loc.localize_next_row(), Error);
}

}  // namespace
}  // namespace seqloc
