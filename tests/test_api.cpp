// The public C++ API (include/seqloc/*.hpp, seqloc::api): the plain Config against the
// engine's config and YAML reader, maps built in code, and the facade Localizer against the
// engine's Localizer answer by answer (the facade is a view, not a second implementation).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "api/convert.hpp"
#include "engine/localizer.hpp"
#include "seqloc/seqloc.hpp"
#include "test_util.hpp"

namespace api = seqloc::api;
using seqloc::test::error_message;

namespace {

void expect_same(const seqloc::LocalizerConfig& a, const seqloc::LocalizerConfig& b) {
  EXPECT_EQ(a.descriptor.method, b.descriptor.method);
  ASSERT_EQ(a.descriptor.channels.size(), b.descriptor.channels.size());
  for (std::size_t i = 0; i < a.descriptor.channels.size(); ++i)
    EXPECT_TRUE(a.descriptor.channels[i] == b.descriptor.channels[i]);
  EXPECT_TRUE(a.descriptor.ldb_selection == b.descriptor.ldb_selection);
  EXPECT_EQ(a.descriptor.thumbnail.width, b.descriptor.thumbnail.width);
  EXPECT_EQ(a.descriptor.thumbnail.height, b.descriptor.thumbnail.height);
  EXPECT_EQ(a.descriptor.thumbnail.patch, b.descriptor.thumbnail.patch);
  EXPECT_EQ(a.descriptor.thumbnail.unit_norm, b.descriptor.thumbnail.unit_norm);
  EXPECT_EQ(a.descriptor.group, b.descriptor.group);
  const seqloc::SearchConfig& x = a.search;
  const seqloc::SearchConfig& y = b.search;
  EXPECT_EQ(x.non_match_cost, y.non_match_cost);
  ASSERT_EQ(x.speeds.size(), y.speeds.size());
  for (std::size_t i = 0; i < x.speeds.size(); ++i) {
    EXPECT_EQ(x.speeds[i].num, y.speeds[i].num);
    EXPECT_EQ(x.speeds[i].den, y.speeds[i].den);
  }
#define SAME(f) EXPECT_EQ(x.f, y.f) << #f
  SAME(speed_change_cost); SAME(speed_entry_cost); SAME(step_min); SAME(step_max);
  SAME(transition_penalty); SAME(sigma); SAME(normalisation); SAME(normalisation_window);
  SAME(contrast_floor); SAME(contrast_leave_one_out); SAME(standout_entry);
  SAME(background_frames); SAME(distinct_radius); SAME(margin_window);
  SAME(off_map_margin); SAME(confidence_center); SAME(confidence_slope); SAME(decay);
  SAME(expansion_rate); SAME(max_nodes); SAME(hypothesis_radius); SAME(switch_cost);
  SAME(lost_window); SAME(lost_fraction); SAME(relocalization_candidates);
  SAME(relocalization_cost); SAME(relocalization_interval); SAME(relocalization_trace);
  SAME(max_lag);
#undef SAME
  EXPECT_EQ(a.float_metric, b.float_metric);
  EXPECT_EQ(a.candidate_index, b.candidate_index);
}

std::string config_path(const std::string& name) {
  return std::string(SEQLOC_SOURCE_DIR) + "/configs/" + name;
}

// A route of `frames` random 256-bit codes; a drive of it is each code with `flips` bits
// flipped (seeded), so the map and the query stream have a known answer: frame k.
std::vector<std::uint64_t> route_codes(std::size_t frames, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::uint64_t> w(frames * 4);
  for (auto& x : w) x = rng();
  return w;
}
std::vector<std::uint64_t> noisy(std::vector<std::uint64_t> w, int flips, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (std::size_t r = 0; r < w.size() / 4; ++r)
    for (int f = 0; f < flips; ++f) {
      const std::size_t bit = rng() % 256;
      w[r * 4 + bit / 64] ^= std::uint64_t{1} << (bit % 64);
    }
  return w;
}

api::SequenceInput binary_sequence(const std::string& name,
                                   std::shared_ptr<std::vector<std::uint64_t>> words) {
  api::SequenceInput s;
  s.name = name;
  s.descriptors.kind = api::DescriptorKind::Binary;
  s.descriptors.data = words->data();
  s.descriptors.rows = words->size() / 4;
  s.descriptors.dims = 256;
  s.descriptors.owner = words;
  return s;
}

// The drive's queries as rows of the map's descriptors.
api::Config code_config() {
  api::Config c;
  c.search.relocalization_trace = 4;  // the QueryHistory path too
  return c;
}

}  // namespace

TEST(ApiConfig, DefaultsAreTheEngineDefaults) {
  expect_same(api::to_engine(api::Config{}), seqloc::LocalizerConfig{});
}

// configs/default.yaml is the engine's default (default_search_config()): a user who drops
// --config, or builds a Config in code, runs the model the file documents.
TEST(ApiConfig, TheDefaultFileIsTheEngineDefault) {
  expect_same(seqloc::load_localizer_config(config_path("default.yaml")), seqloc::LocalizerConfig{});
  const seqloc::LocalizerConfig plain = seqloc::load_localizer_config(config_path("constant-speed.yaml"));
  EXPECT_EQ(plain.search.speeds.size(), 1u);
  EXPECT_EQ(plain.search.off_map_margin, 0.0f);
}

TEST(ApiConfig, LoadConfigReadsWhatTheCommandLineReads) {
  for (const char* name : {"default.yaml", "constant-speed.yaml"}) {
    SCOPED_TRACE(name);
    const std::string p = config_path(name);
    expect_same(api::to_engine(api::load_config(p)), seqloc::load_localizer_config(p));
  }
}

TEST(ApiConfig, BadValuesInCodeAreErrorsNamingTheField) {
  api::Config c;
  c.descriptor.group = 0;
  EXPECT_EQ(error_message([&] { api::check_config(c); }),
            "config: descriptor.group: must be at least 1");
  c = api::Config{};
  c.search.max_nodes = 20'000'000;
  EXPECT_EQ(error_message([&] { api::check_config(c); }),
            "config: localizer.max_nodes: 20000000 is over the limit of 10000000");
  c = api::Config{};
  c.search.speeds = {"1", "x"};
  EXPECT_NE(error_message([&] { api::check_config(c); }).find("config: localizer.speeds: speed 'x'"),
            std::string::npos);
  c = api::Config{};
  c.float_metric = "manhattan";
  EXPECT_NE(error_message([&] { api::check_config(c); }).find("config: localizer.float_metric"),
            std::string::npos);
  c = api::Config{};
  c.descriptor.channels = {"purple"};
  EXPECT_NE(error_message([&] { api::check_config(c); }).find("config: descriptor.channels"),
            std::string::npos);
  // A missing file names the file, as --config does.
  EXPECT_NE(error_message([] { api::load_config("/nonexistent/c.yaml"); }).find("/nonexistent/c.yaml"),
            std::string::npos);
}

TEST(ApiLocalizer, SameAnswersAsTheEngineLocalizer) {
  auto a = std::make_shared<std::vector<std::uint64_t>>(route_codes(300, 1));
  auto b = std::make_shared<std::vector<std::uint64_t>>(noisy(*a, 40, 2));
  std::vector<api::SequenceInput> seqs = {binary_sequence("day", a), binary_sequence("dusk", b)};
  for (std::size_t k = 0; k < 2; ++k)
    for (std::size_t r = 0; r < 300; ++r)
      seqs[k].positions.push_back({1.5 * static_cast<double>(r), 0.0});
  const api::Map map = api::Map::from_descriptors(seqs);
  EXPECT_EQ(map.sequence_count(), 2u);
  EXPECT_EQ(map.frame_count(), 600u);
  EXPECT_GT(map.correspondence_count(), 250u);
  // Zero copy: the map's rows are the caller's.
  EXPECT_EQ(map.descriptors(0).data, a->data());

  const std::vector<std::uint64_t> rain = noisy(*a, 60, 3);
  const api::Config config = code_config();
  api::Localizer facade(map, config);
  seqloc::Localizer engine(map.engine_map(), api::to_engine(config));
  seqloc::DescriptorMatrix q = seqloc::DescriptorMatrix::binary(1, 256);
  std::size_t right = 0;
  for (std::size_t r = 0; r < 300; ++r) {
    std::memcpy(q.mutable_code(0), rain.data() + r * 4, 32);
    const seqloc::LocalizeResult e = engine.localize(q, 0);
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(rain.data() + r * 4);
    const api::Answer x = facade.localize_code(api::Span<std::uint8_t>(bytes, 32));
    ASSERT_EQ(x.query, e.query);
    ASSERT_EQ(x.matched(), e.matched);
    EXPECT_EQ(x.cost, e.cost);
    ASSERT_TRUE(x.confidence.has_value());
    EXPECT_EQ(*x.confidence, e.confidence);
    EXPECT_EQ(x.evaluations, e.evaluations);
    EXPECT_EQ(x.lost, e.lost);
    if (e.matched) {
      EXPECT_EQ(x.sequence, map.sequence_name(e.match.sequence));
      EXPECT_EQ(x.frame, static_cast<std::int64_t>(e.match.frame));
      ASSERT_TRUE(x.position.has_value());
      EXPECT_EQ(x.position->x, 1.5 * e.match.frame);
      if (e.match.frame + 1 >= r && e.match.frame <= r + 1) ++right;
    } else {
      EXPECT_TRUE(x.sequence.empty());
      EXPECT_EQ(x.frame, -1);
    }
  }
  EXPECT_GT(right, 270u);  // the drive is findable: the comparison is not of two failures
  const std::vector<seqloc::PathEntry> ef = engine.finish();
  const std::vector<api::Answer> xf = facade.finish();
  ASSERT_EQ(ef.size(), xf.size());
  for (std::size_t i = 0; i < ef.size(); ++i) {
    EXPECT_EQ(xf[i].query, ef[i].query);
    EXPECT_EQ(xf[i].matched(), ef[i].real);
    if (ef[i].real) {
      EXPECT_EQ(xf[i].frame, static_cast<std::int64_t>(ef[i].match.frame));
    }
  }
}

TEST(ApiLocalizer, ResetReplaysAsAFreshLocalizerAndMovesKeepWorking) {
  auto a = std::make_shared<std::vector<std::uint64_t>>(route_codes(200, 5));
  const api::Map map = api::Map::from_descriptors({binary_sequence("day", a)});
  const std::vector<std::uint64_t> drive = noisy(*a, 50, 6);
  auto run = [&](api::Localizer& loc, std::size_t n) {
    std::vector<api::Answer> out;
    for (std::size_t r = 0; r < n; ++r)
      out.push_back(loc.localize_words(api::Span<std::uint64_t>(drive.data() + r * 4, 4)));
    return out;
  };
  api::Localizer fresh(map, api::Config{});
  const std::vector<api::Answer> want = run(fresh, 150);
  api::Localizer used(map, api::Config{});
  run(used, 77);
  used.reset();
  EXPECT_EQ(used.queries(), 0u);
  api::Localizer moved(std::move(used));
  const std::vector<api::Answer> got = run(moved, 150);
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].query, want[i].query);
    EXPECT_EQ(got[i].frame, want[i].frame);
    EXPECT_EQ(got[i].cost, want[i].cost);
  }
  EXPECT_EQ(error_message([&] { used.queries(); }), "localizer: empty (a moved-from localizer)");
}

TEST(ApiLocalizer, BadQueriesAreErrorsNotCrashes) {
  auto a = std::make_shared<std::vector<std::uint64_t>>(route_codes(50, 7));
  const api::Map map = api::Map::from_descriptors({binary_sequence("day", a)});
  api::Localizer loc(map, api::Config{});
  const std::vector<std::uint8_t> short_code(16, 0);
  EXPECT_EQ(error_message([&] { loc.localize_code(short_code); }),
            "localizer: a query code of 16 bytes; the map's codes are 256 bits (32 bytes)");
  const std::vector<float> v(256, 0.f);
  EXPECT_EQ(error_message([&] { loc.localize(api::Span<float>(v)); }),
            "localizer: a float vector was given; the map's descriptors are 256-bit binary codes");
  EXPECT_EQ(error_message([&] { loc.localize_file("/nonexistent/q.png"); }),
            "/nonexistent/q.png: no such file");
  // A map of external descriptors takes no images.
  const std::uint8_t px[4] = {1, 2, 3, 4};
  EXPECT_NE(error_message([&] { loc.localize(api::ImageView{px, 2, 2, 1, 0}); }).find("not images"),
            std::string::npos);
  EXPECT_EQ(loc.queries(), 0u);

  // Float maps: NaN queries and rows are refused naming the value.
  auto f = std::make_shared<std::vector<float>>(20 * 8, 0.5f);
  for (std::size_t i = 0; i < f->size(); ++i) (*f)[i] = static_cast<float>(i % 13);
  api::SequenceInput s;
  s.name = "floats";
  s.descriptors = {api::DescriptorKind::Float, f->data(), 20, 8, f};
  const api::Map fm = api::Map::from_descriptors({s});
  EXPECT_EQ(fm.descriptor_kind(), api::DescriptorKind::Float);
  api::Localizer fl(fm, api::Config{});
  std::vector<float> nan(8, 1.f);
  nan[3] = std::nanf("");
  EXPECT_EQ(error_message([&] { fl.localize(api::Span<float>(nan)); }),
            "localizer: query value 3 is NaN or infinite");
  auto bad = std::make_shared<std::vector<float>>(*f);
  (*bad)[17] = INFINITY;
  s.descriptors = {api::DescriptorKind::Float, bad->data(), 20, 8, bad};
  EXPECT_EQ(error_message([&] { api::Map::from_descriptors({s}); }),
            "sequence 'floats': row 2, value 1 is NaN or infinite");
}

TEST(ApiMap, SaveAndLoadKeepTheAnswers) {
  seqloc::test::TempDir tmp;
  auto a = std::make_shared<std::vector<std::uint64_t>>(route_codes(120, 9));
  const api::Map map = api::Map::from_descriptors({binary_sequence("day", a)});
  map.save(tmp.file("m"));
  EXPECT_NE(error_message([&] { map.save(tmp.file("m")); }).find("exists"), std::string::npos);
  const api::Map back = api::Map::load(tmp.file("m"));
  EXPECT_EQ(back.sequence_name(0), "day");
  EXPECT_EQ(back.frame_count(), 120u);
  EXPECT_TRUE(back.external_descriptors());
  const std::vector<std::uint64_t> drive = noisy(*a, 30, 10);
  api::Localizer x(map, api::Config{});
  api::Localizer y(back, api::Config{});
  for (std::size_t r = 0; r < 120; ++r) {
    const api::Span<std::uint64_t> q(drive.data() + r * 4, 4);
    const api::Answer p = x.localize_words(q), o = y.localize_words(q);
    EXPECT_EQ(p.frame, o.frame);
    EXPECT_EQ(p.cost, o.cost);
  }
  EXPECT_NE(error_message([&] { api::Map::load(tmp.file("none")); }).find(tmp.file("none")),
            std::string::npos);
}
