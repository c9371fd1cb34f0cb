// The registry of the harness's methods (eval/eval_methods.hpp): every registered method
// runs through it on a small synthetic drive (a map that the queries revisit with noise,
// FAB-MAP words of synthetic images) and finds the places; its runs equal the methods'
// functions called directly; an unknown name is an error listing the registered ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <set>

#include <opencv2/imgproc.hpp>

#include "eval/eval_fabmap.hpp"
#include "eval/eval_methods.hpp"
#include "features/distance.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

constexpr std::size_t kFrames = 40;
constexpr std::size_t kBits = 256;

// Query i = map frame i with 20 of 256 bits flipped.
DescriptorMatrix noisy(const DescriptorMatrix& ref, std::uint64_t seed) {
  DescriptorMatrix q = ref.copy_rows(0, ref.rows());
  std::mt19937_64 rng(seed);
  for (std::size_t r = 0; r < q.rows(); ++r)
    for (int k = 0; k < 20; ++k) {
      const std::size_t b = rng() % kBits;
      q.set_bit(r, b, !q.bit(r, b));
    }
  return q;
}

Map binary_map(const DescriptorMatrix& codes) {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = kBits;
  spec.method = "external";
  Map map(spec);
  SequenceParts p;
  p.name = "drive";
  p.descriptors = codes.copy_rows(0, codes.rows());
  map.add_sequence(Sequence(std::move(p)));
  return map;
}

// A route of coloured blobs (test_util.hpp), the same strip for every frame.
cv::Mat route_frame(int i, int shift, std::uint64_t noise_seed) {
  return test::route_frame(11, static_cast<int>(kFrames), 3, i, shift, noise_seed);
}

const std::string kFabMapConfig =
    "fabmap:\n"
    "  features: {type: kaze, upscale: 1.0, max_features: 200}\n"
    "  channels:\n"
    "    - {channel: grey, threshold: 0.0005, words: 60}\n"
    "  vocabulary: {lookup: exact, iterations: 5, max_descriptors: 20000, seed: 1}\n"
    "  tree: {candidates: 64, smoothing: 1.0}\n"
    "  detector: {p_z_given_e: 0.39, p_z_given_not_e: 0.0}\n"
    "  new_place: {samples: 0, seed: 1, prior: 0.5}\n"
    "  grouping: {size: 1, min_count: 1}\n"
    "  motion: {enabled: false, window: 2, uniform: 0.1}\n";

struct Drive {
  explicit Drive(DescriptorMatrix codes) : ref(std::move(codes)), map(binary_map(ref)) {}
  DescriptorMatrix ref, queries;
  Map map;
  LocalizerConfig config;
  GroundTruth truth;
  FabMapWords words;
  MethodInputs inputs;
  int fabmap_loads = 0;
};

std::unique_ptr<Drive> make_drive(const test::TempDir& dir) {
  auto d = std::make_unique<Drive>(test::random_codes(kFrames, kBits, 3));
  d->queries = noisy(d->ref, 4);
  d->truth = truth_by_alignment(kFrames, 0, static_cast<std::uint32_t>(kFrames), 1);
  std::ofstream(dir.file("fab.yaml")) << kFabMapConfig;
  d->words.config = fabmap::load_fabmap_config(dir.file("fab.yaml"));
  std::vector<cv::Mat> train;
  for (int i = 0; i < static_cast<int>(kFrames); ++i)
    train.push_back(route_frame(i, 0, 100 + static_cast<std::uint64_t>(i)));
  d->words.model = fabmap::train_fabmap_model(train, d->words.config);
  for (int i = 0; i < static_cast<int>(kFrames); ++i) {
    d->words.map_words.push_back(d->words.model.describe(train[static_cast<std::size_t>(i)]));
    d->words.query_words.push_back(
        d->words.model.describe(route_frame(i, 3, 500 + static_cast<std::uint64_t>(i))));
  }
  d->inputs.map = &d->map;
  d->inputs.queries = &d->queries;
  d->inputs.config = &d->config;
  d->inputs.truth = &d->truth;
  d->inputs.options.sweep_points = 5;
  d->inputs.options.ablem_length = 5;
  d->inputs.options.seqslam_ds = 4;
  d->inputs.options.fabmap_group = {2, 1};
  // The same words for both stacks (the colour runners are exercised on the grey model).
  Drive* raw = d.get();
  d->inputs.fabmap = [raw](FabMapStack) -> const FabMapWords& {
    ++raw->fabmap_loads;
    return raw->words;
  };
  return d;
}

// One drive for every test of the file (training the FAB-MAP model takes a second or two).
const Drive& shared_drive() {
  static const test::TempDir dir;
  static const std::unique_ptr<Drive> drive = make_drive(dir);
  return *drive;
}

TEST(EvalMethods, EveryRegisteredMethodRunsAndFindsThePlaces) {
  const Drive* d = &shared_drive();
  std::set<std::string> names;
  for (const EvalMethod& m : eval_methods()) {
    SCOPED_TRACE(m.name);
    EXPECT_TRUE(names.insert(m.name).second) << "registered twice";
    EXPECT_FALSE(m.description.empty());
    EXPECT_TRUE(m.has_need(kNeedsDescriptors));
    EXPECT_EQ(&eval_method(m.name), &m);
    const MethodResult r = run_eval_method(m, d->inputs);
    EXPECT_EQ(r.run.name, m.name);
    EXPECT_EQ(r.report.name, m.name);
    EXPECT_EQ(r.run.best.size(), kFrames);
    EXPECT_EQ(r.report.queries, kFrames);
    // An easy drive: every method is far above chance (3 frames of 40); ABLE-M and
    // SeqSLAM have no answer for the first queries of their windows; FAB-MAP's 60 words of
    // 40 training images tell fewer places apart than the descriptors.
    EXPECT_GT(r.report.accuracy.best_accuracy(), m.has_need(kNeedsImages) ? 0.25 : 0.6);
    EXPECT_EQ(r.run.decides, m.search.has_value() || m.name == "graph-fabmap");
    EXPECT_EQ(m.has_need(kNeedsImages), m.name.find("fabmap") != std::string::npos);
  }
  for (const char* n : {"graph", "exact", "fi", "ablem", "seqslam", "fabmap", "fabmap-group",
                        "fabmap-colour", "fabmap-colour-group", "graph-fabmap"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_EQ(default_eval_methods(), (std::vector<std::string>{"graph", "exact", "fi", "ablem", "seqslam"}));
  EXPECT_GT(d->fabmap_loads, 0);
}

TEST(EvalMethods, RunsEqualTheMethodsCalledDirectly) {
  const Drive* d = &shared_drive();
  auto same = [](const MethodRun& a, const MethodRun& b) {
    ASSERT_EQ(a.best.size(), b.best.size());
    for (std::size_t q = 0; q < a.best.size(); ++q) {
      EXPECT_EQ(a.best[q].present, b.best[q].present) << q;
      EXPECT_EQ(a.best[q].match, b.best[q].match) << q;
      EXPECT_EQ(a.best[q].score, b.best[q].score) << q;
    }
  };
  same(run_eval_method("fi", d->inputs).run, run_fi(d->map, d->queries, d->config.float_metric));
  same(run_eval_method("ablem", d->inputs).run, run_ablem(d->map, d->queries, 5));
  same(run_eval_method("graph", d->inputs).run, run_graph(d->map, d->queries, d->config));
  same(run_search_once(eval_method("exact"), d->map, d->queries, d->config),
       run_exact(d->map, d->queries, d->config));
  fabmap::FabMapConfig grouped = d->words.config;
  grouped.grouping = {2, 1};
  same(run_eval_method("fabmap-group", d->inputs).run,
       run_fabmap_words(d->map, d->words.map_words, d->words.query_words, d->words.model, grouped));
  // --no-sweep: the searches' accuracy is the configured m's alone.
  MethodInputs once = d->inputs;
  once.options.sweep = false;
  const MethodResult g = run_eval_method("graph", once);
  ASSERT_EQ(g.report.accuracy.points.size(), 1u);
  EXPECT_EQ(g.report.accuracy.points[0].m, d->config.search.non_match_cost);
  EXPECT_GT(run_eval_method("graph", d->inputs).report.accuracy.points.size(), 1u);
}

TEST(EvalMethods, MatrixMethodsAndErrors) {
  const Drive* d = &shared_drive();
  // Unknown: the registered names in the message, from the caller's option.
  const std::string unknown = test::error_message([] { eval_method("netvlad", "--methods"); });
  EXPECT_NE(unknown.find("--methods"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("unknown method 'netvlad'"), std::string::npos) << unknown;
  for (const EvalMethod& m : eval_methods())
    EXPECT_NE(unknown.find(m.name), std::string::npos) << unknown;
  EXPECT_NE(test::error_message([&] { run_eval_method("magic", d->inputs); }).find("'magic'"),
            std::string::npos);
  // A FAB-MAP method without a model (Python's evaluate): refused, naming the method.
  MethodInputs plain = d->inputs;
  plain.fabmap = {};
  const std::string nomodel = test::error_message([&] { run_eval_method("fabmap", plain); });
  EXPECT_NE(nomodel.find("fabmap"), std::string::npos) << nomodel;
  EXPECT_NE(nomodel.find("FAB-MAP model"), std::string::npos) << nomodel;
  // Matrices: the searches run on one, the others refuse.
  std::vector<float> costs(kFrames * kFrames);
  for (std::size_t q = 0; q < kFrames; ++q)
    for (std::size_t f = 0; f < kFrames; ++f)
      costs[q * kFrames + f] =
          static_cast<float>(hamming_distance(d->queries.code(q), d->ref.code(f), kBits / 64)) / kBits;
  const MatrixCosts mat(kFrames, kFrames, std::move(costs), MatrixCosts::Values::Cost);
  std::vector<std::string> on_matrix;
  for (const EvalMethod& m : eval_methods())
    if (m.run_matrix) {
      on_matrix.push_back(m.name);
      const MethodResult r = run_eval_method_on_matrix(m, mat, d->config, d->truth, d->inputs.options);
      EXPECT_GT(r.report.accuracy.best_accuracy(), 0.6) << m.name;
    }
  EXPECT_EQ(on_matrix, (std::vector<std::string>{"graph", "exact"}));
  const std::string fi = test::error_message([&] {
    run_eval_method_on_matrix(eval_method("fi"), mat, d->config, d->truth, d->inputs.options);
  });
  EXPECT_NE(fi.find("cannot run on a matrix"), std::string::npos) << fi;
  EXPECT_NE(test::error_message([&] {
              run_search_once(eval_method("seqslam"), d->map, d->queries, d->config);
            }).find("not a search"),
            std::string::npos);
  // The table of --list-methods: one line per method.
  const std::string table = eval_methods_table();
  EXPECT_EQ(static_cast<std::size_t>(std::count(table.begin(), table.end(), '\n')),
            eval_methods().size());
  EXPECT_NE(table.find("graph-fabmap"), std::string::npos);
}

}  // namespace
}  // namespace seqloc
