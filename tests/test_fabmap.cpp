// FAB-MAP (issue 7): Chow-Liu tree, inference through the inverted index against a plain
// evaluation, posteriors, k-majority, grouping, vocabulary / model files, config, harness.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "engine/localizer.hpp"
#include "eval/eval_fabmap.hpp"
#include "fabmap/chow_liu.hpp"
#include "fabmap/config.hpp"
#include "fabmap/fabmap.hpp"
#include "fabmap/inference.hpp"
#include "fabmap/model.hpp"
#include "fabmap/vocabulary.hpp"
#include "features/describer.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "maps/map_io.hpp"
#include "test_util.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace seqloc {
namespace {

using fabmap::Bag;
using fabmap::WordCounts;

using test::error_message;

// Samples of a known tree over 8 binary words: each child copies its parent except with
// its own flip probability (all different, so the maximum spanning tree is unique).
std::vector<Bag> tree_samples(const std::vector<int>& parent, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Bag> bags;
  for (std::size_t s = 0; s < n; ++s) {
    std::vector<int> z(parent.size());
    for (std::size_t q = 0; q < parent.size(); ++q) {  // parents come first
      if (parent[q] < 0)
        z[q] = u(rng) < 0.5;
      else
        z[q] = u(rng) < 0.04 + 0.03 * static_cast<double>(q)
                   ? !z[static_cast<std::size_t>(parent[q])]
                   : z[static_cast<std::size_t>(parent[q])];
    }
    Bag b;
    for (std::size_t q = 0; q < z.size(); ++q)
      if (z[q]) b.push_back(static_cast<std::uint32_t>(q));
    bags.push_back(b);
  }
  return bags;
}

TEST(FabMapChowLiu, MutualInformationByHand) {
  EXPECT_NEAR(fabmap::mutual_information(4, 2, 2, 2), std::log(2.0), 1e-12);  // copies
  EXPECT_NEAR(fabmap::mutual_information(4, 2, 2, 1), 0.0, 1e-12);            // independent
  EXPECT_NEAR(fabmap::mutual_information(4, 2, 2, 0), std::log(2.0), 1e-12);  // opposites
}

TEST(FabMapChowLiu, RecoversAKnownTree) {
  const std::vector<int> parent{-1, 0, 0, 1, 1, 2, 5, 3};
  const std::vector<Bag> bags = tree_samples(parent, 4000, 7);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> want;
  for (std::size_t q = 1; q < parent.size(); ++q)
    want.emplace_back(std::min<std::uint32_t>(q, parent[q]), std::max<std::uint32_t>(q, parent[q]));
  std::sort(want.begin(), want.end());
  const fabmap::ChowLiuTree exact = fabmap::train_chow_liu(bags, 8);
  EXPECT_EQ(fabmap::tree_edges(exact), want);
  EXPECT_NO_THROW(exact.validate("tree"));
  // With 2 candidates per word the strongest partners still hold every tree edge.
  fabmap::ChowLiuOptions few;
  few.candidates = 2;
  EXPECT_EQ(fabmap::tree_edges(fabmap::train_chow_liu(bags, 8, few)), want);
  // p(z_3 = 1 | z_1 = 1) is high (a copy with 13 % flips), p(z_3 = 1 | z_1 = 0) low.
  EXPECT_GT(exact.p_z_given_p[3], 0.8);
  EXPECT_LT(exact.p_z_given_np[3], 0.2);
}

// The sparse candidate search rests on this: with no co-occurrence, the mutual information
// of a word with count a and one with count b grows with b (while a + b <= n).
TEST(FabMapChowLiu, MutualInformationWithoutCoOccurrenceGrowsWithTheCount) {
  for (std::size_t a : {1u, 5u, 40u, 90u})
    for (std::size_t b = 1; a + b <= 100; ++b)
      EXPECT_LT(fabmap::mutual_information(100, a, b - 1, 0), fabmap::mutual_information(100, a, b, 0))
          << "a " << a << " b " << b;
}

// Sum of the mutual information of a tree's edges over the bags.
double tree_information(const std::vector<Bag>& bags, std::size_t words, const fabmap::ChowLiuTree& t) {
  std::vector<std::set<std::uint32_t>> in(words);
  for (std::uint32_t b = 0; b < bags.size(); ++b)
    for (std::uint32_t w : bags[b]) in[w].insert(b);
  double sum = 0;
  for (std::size_t q = 0; q < words; ++q) {
    if (t.parent[q] < 0) continue;
    const auto& x = in[q];
    const auto& y = in[static_cast<std::size_t>(t.parent[q])];
    std::size_t both = 0;
    for (std::uint32_t b : x) both += y.count(b);
    sum += fabmap::mutual_information(bags.size(), x.size(), y.size(), both);
  }
  return sum;
}

// The sparse search gives a tree as good as the plain search's (every pair costed) on
// sparse bags of words with very different frequencies, for few and for all candidates.
TEST(FabMapChowLiu, SparseCandidatesEqualEveryPair) {
  std::mt19937_64 rng(17);
  const std::size_t words = 300;
  std::vector<Bag> bags(400);
  for (auto& b : bags) {
    for (std::uint32_t q = 0; q < words; ++q) {
      const double p = 0.3 / (1.0 + q / 10.0);  // word q is seen less often as q grows
      const bool seen = static_cast<double>(rng() % 100000) < 100000 * p ||
                        (q > 0 && !b.empty() && b.back() == q - 1 && rng() % 3 == 0);
      if (seen) b.push_back(q);
    }
  }
  for (std::size_t candidates : {3u, 16u, 299u}) {
    fabmap::ChowLiuOptions sparse, plain;
    sparse.candidates = plain.candidates = candidates;
    plain.exhaustive_pairs = true;
    const fabmap::ChowLiuTree a = fabmap::train_chow_liu(bags, words, sparse);
    const fabmap::ChowLiuTree b = fabmap::train_chow_liu(bags, words, plain);
    // Both are maximum spanning trees of the same candidate graph: the same total mutual
    // information (the edges themselves may differ only between equal weights, e.g. where
    // a never-seen word hangs, 0 with everyone).
    EXPECT_NEAR(tree_information(bags, words, a), tree_information(bags, words, b), 1e-9)
        << candidates << " candidates";
    std::size_t same = 0;
    for (std::size_t q = 0; q < words; ++q) same += a.parent[q] == b.parent[q];
    EXPECT_GE(same, words - 3) << candidates << " candidates";
  }
}

fabmap::ChowLiuTree random_tree(std::size_t words, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Bag> bags(200);
  for (auto& b : bags) {
    for (std::uint32_t q = 0; q < words; ++q)
      if (rng() % 4 == 0 || (q > 0 && !b.empty() && b.back() == q - 1 && rng() % 2)) b.push_back(q);
  }
  return fabmap::train_chow_liu(bags, words);
}

Bag random_bag(std::size_t words, double p, std::mt19937_64& rng) {
  Bag b;
  for (std::uint32_t q = 0; q < words; ++q)
    if (static_cast<double>(rng() % 1000) < 1000 * p) b.push_back(q);
  return b;
}

TEST(FabMapInference, InvertedIndexEqualsFullEvaluation) {
  const std::size_t V = 40;
  const fabmap::ChowLiuTree tree = random_tree(V, 3);
  for (double pzne : {0.0, 0.05}) {
    fabmap::DetectorModel det;
    det.p_z_given_not_e = pzne;
    fabmap::PlaceIndex index(tree, det);
    std::mt19937_64 rng(11);
    index.add_place({});  // an empty place: its likelihood is the base
    for (int p = 0; p < 25; ++p) index.add_place(random_bag(V, 0.2, rng));
    std::vector<Bag> queries{{}, random_bag(V, 1.0, rng)};
    for (int i = 0; i < 10; ++i) queries.push_back(random_bag(V, 0.25, rng));
    for (const Bag& q : queries) {
      const auto fast = index.log_likelihoods(q);
      const auto slow = index.log_likelihoods_brute(q);
      ASSERT_EQ(fast.size(), slow.size());
      for (std::size_t p = 0; p < fast.size(); ++p)
        EXPECT_NEAR(fast[p], slow[p], 1e-9 * std::max(1.0, std::abs(slow[p])));
      EXPECT_NEAR(index.base_log_likelihood(q), slow[0], 1e-9 * std::max(1.0, std::abs(slow[0])));
    }
  }
}

TEST(FabMapInference, LikelihoodIsADistributionOverObservations) {
  // p(Z | L) summed over all 2^V observations is one, for a place with and without words.
  const std::size_t V = 7;
  const fabmap::ChowLiuTree tree = random_tree(V, 5);
  fabmap::PlaceIndex index(tree, fabmap::DetectorModel{});
  index.add_place({});
  index.add_place({0, 2, 3});
  index.add_place({1, 4, 5, 6});
  std::vector<double> total(3, 0.0);
  for (unsigned mask = 0; mask < (1u << V); ++mask) {
    Bag z;
    for (std::uint32_t q = 0; q < V; ++q)
      if (mask & (1u << q)) z.push_back(q);
    const auto ll = index.log_likelihoods(z);
    for (std::size_t p = 0; p < 3; ++p) total[p] += std::exp(ll[p]);
  }
  for (double t : total) EXPECT_NEAR(t, 1.0, 1e-12);
}

TEST(FabMapInference, PosteriorOfPlacesAndNewPlaceSumsToOne) {
  const std::size_t V = 30;
  const fabmap::ChowLiuTree tree = random_tree(V, 9);
  fabmap::PlaceIndex places(tree, fabmap::DetectorModel{}), samples(tree, fabmap::DetectorModel{});
  std::mt19937_64 rng(2);
  std::vector<Bag> bags;
  for (int p = 0; p < 12; ++p)
    bags.push_back(random_bag(V, 0.2, rng)), places.add_place(bags.back());
  for (int s = 0; s < 8; ++s) samples.add_place(random_bag(V, 0.2, rng));
  for (double prior : {0.0, 0.5, 0.9}) {
    for (const Bag& q : {bags[3], random_bag(V, 0.2, rng), Bag{}}) {
      const auto post =
          fabmap::posterior(places.log_likelihoods(q), samples.log_likelihoods(q), prior);
      double sum = std::exp(post.log_p_new);
      for (double lp : post.log_p_place) sum += std::exp(lp);
      EXPECT_NEAR(sum, 1.0, 1e-12);
      if (prior == 0.0) {
        EXPECT_EQ(std::exp(post.log_p_new), 0.0);
      }
    }
    // A place's own bag as the query: that place is the most probable one.
    const auto post =
        fabmap::posterior(places.log_likelihoods(bags[3]), samples.log_likelihoods(bags[3]), prior);
    EXPECT_EQ(std::max_element(post.log_p_place.begin(), post.log_p_place.end()) -
                  post.log_p_place.begin(),
              3);
  }
}

TEST(FabMapInference, MotionPriorByHand) {
  // All mass on place 1; window 1: places 1 and 2 share half, everyone gets 0.5 / 5.
  const auto prior = fabmap::motion_prior({0, 1, 0, 0, 0}, 1, 0.5);
  const std::vector<double> want{0.1, 0.35, 0.35, 0.1, 0.1};
  ASSERT_EQ(prior.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(prior[i], want[i], 1e-12);
  // With a prior the posterior still sums to one, and the prior moves the answer.
  const std::vector<double> ll{-10, -10, -10.2, -10, -10};
  const auto flat = fabmap::posterior(ll, {-11}, 0.5);
  const auto moved = fabmap::posterior(ll, {-11}, 0.5, &prior);
  double sum = std::exp(moved.log_p_new);
  for (double lp : moved.log_p_place) sum += std::exp(lp);
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_GT(moved.log_p_place[2], moved.log_p_place[0]);
  EXPECT_LT(flat.log_p_place[2], flat.log_p_place[0]);
  EXPECT_NEAR(std::exp(moved.log_p_new), std::exp(flat.log_p_new), 0.2);
}

TEST(FabMapVocabulary, KMajorityByHand) {
  // Two clusters of one-byte codes: {0x00, 0x01, 0x02} and {0xFF, 0xFE, 0xFD}: the majority
  // bits are 0x00 and 0xFF whichever rows start.
  const std::vector<std::uint8_t> v{0x00, 0xFF, 0x01, 0xFE, 0x02, 0xFD};
  cv::Mat rows(6, 1, CV_8U);
  for (int i = 0; i < 6; ++i) rows.at<std::uint8_t>(i, 0) = v[static_cast<std::size_t>(i)];
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    std::vector<int> labels;
    const cv::Mat c = k_majority(rows, 2, 10, seed, &labels);
    std::set<int> centres{c.at<std::uint8_t>(0, 0), c.at<std::uint8_t>(1, 0)};
    EXPECT_EQ(centres, (std::set<int>{0x00, 0xFF})) << "seed " << seed;
    EXPECT_EQ(labels[0], labels[2]);
    EXPECT_EQ(labels[0], labels[4]);
    EXPECT_EQ(labels[1], labels[3]);
    EXPECT_EQ(labels[1], labels[5]);
    EXPECT_NE(labels[0], labels[1]);
  }
  EXPECT_NE(error_message([&] { k_majority(rows, 7, 10, 1); }).find("distinct"), std::string::npos);
}

cv::Mat random_floats(int rows, std::uint64_t seed) {
  cv::Mat m(rows, 64, CV_32F);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::NORMAL, 0, 1);
  return m;
}

TEST(FabMapVocabulary, TrainsReproduciblyAndRoundTrips) {
  test::TempDir dir;
  const cv::Mat data = random_floats(600, 1);
  VocabularyTrainConfig cfg;
  cfg.words = 20;
  const Vocabulary a = Vocabulary::train(data, LocalFeatureType::Kaze, cfg);
  const Vocabulary b = Vocabulary::train(data, LocalFeatureType::Kaze, cfg);
  EXPECT_EQ(cv::norm(a.centres(), b.centres(), cv::NORM_INF), 0.0);
  a.save(dir.file("v.yml"));
  const Vocabulary c = Vocabulary::load(dir.file("v.yml"), LocalFeatureType::Kaze);
  EXPECT_EQ(cv::norm(a.centres(), c.centres(), cv::NORM_INF), 0.0);
  EXPECT_EQ(a.words_of(data), c.words_of(data));
  // Another feature type than asked for: refused, naming the file and both types.
  const std::string msg =
      error_message([&] { Vocabulary::load(dir.file("v.yml"), LocalFeatureType::Orb); });
  EXPECT_NE(msg.find(dir.file("v.yml")), std::string::npos) << msg;
  EXPECT_NE(msg.find("'kaze'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'orb'"), std::string::npos) << msg;
  // Truncated: refused with the file named.
  std::string text;
  {
    std::ifstream in(dir.file("v.yml"));
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (std::size_t cut : {text.size() / 2, text.size() - 12, std::size_t{10}}) {
    std::ofstream(dir.file("t.yml")) << text.substr(0, cut);
    const std::string m =
        error_message([&] { Vocabulary::load(dir.file("t.yml"), LocalFeatureType::Kaze); });
    EXPECT_NE(m.find(dir.file("t.yml")), std::string::npos) << m;
    EXPECT_NE(m, "(no error)");
  }
  // Another version.
  std::string v2 = text;
  v2.replace(v2.find("format_version: 1"), 17, "format_version: 2");
  std::ofstream(dir.file("v2.yml")) << v2;
  EXPECT_NE(error_message([&] {
              Vocabulary::load(dir.file("v2.yml"), LocalFeatureType::Kaze);
            }).find("format_version 2"),
            std::string::npos);
}

TEST(FabMapVocabulary, BinaryVocabularyAndKdTreeLookup) {
  // Binary: k-majority words, exact Hamming lookup, round trip.
  test::TempDir dir;
  cv::Mat codes(300, 32, CV_8U);
  cv::RNG(4).fill(codes, cv::RNG::UNIFORM, 0, 256);
  VocabularyTrainConfig cfg;
  cfg.words = 10;
  const Vocabulary orb = Vocabulary::train(codes, LocalFeatureType::Orb, cfg);
  orb.save(dir.file("o.yml"));
  EXPECT_EQ(Vocabulary::load(dir.file("o.yml"), LocalFeatureType::Orb).words_of(codes),
            orb.words_of(codes));
  cfg.lookup = WordLookup::KdTree;
  EXPECT_THROW(Vocabulary::train(codes, LocalFeatureType::Orb, cfg), Error);
  // Float kd-tree: reproducible, and mostly the exact word.
  const cv::Mat data = random_floats(2000, 5);
  cfg.words = 100;
  const Vocabulary kd = Vocabulary::train(data, LocalFeatureType::Kaze, cfg);
  const Vocabulary kd2(LocalFeatureType::Kaze, kd.centres().clone(), WordLookup::KdTree);
  const auto words = kd.words_of(data);
  EXPECT_EQ(words, kd2.words_of(data));
  const auto exact = kd.exact_words_of(data);
  std::size_t same = 0;
  for (std::size_t i = 0; i < words.size(); ++i) same += words[i] == exact[i];
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(words.size()), 0.7);
}

TEST(FabMapBags, GroupingThresholdByHand) {
  const std::vector<WordCounts> frames{
      {{1, 1}, {2, 1}}, {{1, 1}, {3, 1}}, {{4, 2}}, {{2, 1}}, {{2, 1}, {5, 3}}};
  fabmap::Grouping g;
  g.size = 3;
  g.min_count = 2;
  const auto bags = fabmap::group_bags(frames, g);
  ASSERT_EQ(bags.size(), 2u);
  EXPECT_EQ(bags[0], (Bag{1, 4}));  // 1 seen twice, 4 twice in one frame; 2 and 3 once
  EXPECT_EQ(bags[1], (Bag{2, 5}));  // the short last group: frames 3 and 4
  g.size = 1;
  g.min_count = 1;
  EXPECT_EQ(fabmap::group_bags(frames, g)[1], (Bag{1, 3}));
  EXPECT_EQ(fabmap::count_words({3, 1, 3, 3}), (WordCounts{{1, 1}, {3, 3}}));
}

std::string config_text(const std::string& type = "kaze", const std::string& extra = "",
                        int words = 40) {
  return "fabmap:\n"
         "  features: {type: " +
         type +
         ", upscale: 1.0, max_features: 200}\n"
         "  channels:\n"
         "    - {channel: grey, threshold: " +
         std::string(type == "orb" ? "10" : "0.0005") + ", words: " + std::to_string(words) +
         "}\n"
         "  vocabulary: {lookup: exact, iterations: 5, max_descriptors: 20000, seed: 1}\n"
         "  tree: {candidates: 64, smoothing: 1.0}\n"
         "  detector: {p_z_given_e: 0.39, p_z_given_not_e: 0.0}\n"
         "  new_place: {samples: 0, seed: 1, prior: 0.5}\n"
         "  grouping: {size: 1, min_count: 1" +
         extra +
         "}\n"
         "  motion: {enabled: false, window: 2, uniform: 0.1}\n";
}

fabmap::FabMapConfig config_from(const std::string& text, const test::TempDir& dir) {
  std::ofstream(dir.file("c.yaml")) << text;
  return fabmap::load_fabmap_config(dir.file("c.yaml"));
}

TEST(FabMapConfig, StrictKeys) {
  test::TempDir dir;
  EXPECT_NO_THROW(config_from(config_text(), dir));
  EXPECT_NE(error_message([&] {
              config_from(config_text("kaze", ", extra: 1"), dir);
            }).find("unknown key 'extra'"),
            std::string::npos);
  std::string missing = config_text();
  missing.replace(missing.find("  tree:"), missing.find("  detector:") - missing.find("  tree:"),
                  "");
  EXPECT_NE(error_message([&] { config_from(missing, dir); }).find("missing key 'tree'"),
            std::string::npos);
  std::string typed = config_text();
  typed.replace(typed.find("words: 40"), 9, "words: many");
  EXPECT_NE(error_message([&] { config_from(typed, dir); }).find("words"), std::string::npos);
  EXPECT_NE(error_message([&] { config_from(config_text("surf"), dir); }).find("surf"),
            std::string::npos);
  EXPECT_NO_THROW(
      fabmap::load_fabmap_config(std::string(SEQLOC_SOURCE_DIR) + "/configs/fabmap.yaml"));
}

// A synthetic route: a long strip of coloured blobs (seeded); frame i is the 128 x 96 window
// at x = 24 i (consecutive frames overlap, as along a drive), shifted by `shift` pixels and
// with seeded noise.
cv::Mat route_frame(std::uint64_t route, int i, int shift, std::uint64_t noise_seed) {
  return test::route_frame(route, 60, 5, i, shift, noise_seed);
}
TEST(FabMapModel, TrainsSavesLoadsAndRefusesOtherFiles) {
  test::TempDir dir;
  const fabmap::FabMapConfig cfg = config_from(config_text(), dir);
  std::vector<cv::Mat> train;
  for (int i = 0; i < 30; ++i)
    train.push_back(route_frame(3, i, 0, 100 + static_cast<std::uint64_t>(i)));
  const fabmap::FabMapModel m = fabmap::train_fabmap_model(train, cfg);
  EXPECT_EQ(m.words(), 40u);
  EXPECT_EQ(m.samples.size(), 30u);
  m.save(dir.file("m.fabmap"));
  const fabmap::FabMapModel l = fabmap::FabMapModel::load(dir.file("m.fabmap"), &cfg);
  EXPECT_EQ(l.tree.parent, m.tree.parent);
  EXPECT_EQ(l.tree.p_z_given_p, m.tree.p_z_given_p);
  EXPECT_EQ(l.samples, m.samples);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(l.describe(train[static_cast<std::size_t>(i)]),
              m.describe(train[static_cast<std::size_t>(i)]));
  // Trained twice: the same model.
  const fabmap::FabMapModel again = fabmap::train_fabmap_model(train, cfg);
  EXPECT_EQ(again.tree.parent, m.tree.parent);
  EXPECT_EQ(cv::norm(again.channels[0].vocabulary.centres(), m.channels[0].vocabulary.centres(),
                     cv::NORM_INF),
            0.0);
  // A config asking for ORB: the model (of KAZE words) is refused, naming the file.
  const fabmap::FabMapConfig orb = config_from(config_text("orb"), dir);
  const std::string msg =
      error_message([&] { fabmap::FabMapModel::load(dir.file("m.fabmap"), &orb); });
  EXPECT_NE(msg.find(dir.file("m.fabmap")), std::string::npos) << msg;
  EXPECT_NE(msg.find("'orb'"), std::string::npos) << msg;
  // Truncated or corrupt: refused, naming the file.
  std::string text;
  {
    std::ifstream in(dir.file("m.fabmap"));
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(dir.file("cut.fabmap")) << text.substr(0, text.size() * 2 / 3);
  const std::string cut =
      error_message([&] { fabmap::FabMapModel::load(dir.file("cut.fabmap"), &cfg); });
  EXPECT_NE(cut.find(dir.file("cut.fabmap")), std::string::npos) << cut;
  std::string bad = text;
  bad.replace(bad.find("parent:"), 7, "parnet:");
  std::ofstream(dir.file("bad.fabmap")) << bad;
  EXPECT_NE(error_message([&] { fabmap::FabMapModel::load(dir.file("bad.fabmap"), &cfg); }),
            "(no error)");
  EXPECT_NE(error_message([&] {
              fabmap::FabMapModel::load(dir.file("none.fabmap"));
            }).find("none.fabmap"),
            std::string::npos);
}

Map descriptor_map(std::size_t frames) {
  Map map(Describer(DescriptorConfig{}).spec());
  SequenceParts p;
  p.name = "ref";
  p.descriptors = test::random_codes(frames, 256, 1);
  map.add_sequence(Sequence(std::move(p)));
  return map;
}

TEST(FabMapHarness, FindsThePlacesOfSyntheticImagesWithAndWithoutGrouping) {
  test::TempDir dir;
  fabmap::FabMapConfig cfg = config_from(config_text("kaze", "", 300), dir);
  std::vector<cv::Mat> train;
  for (int i = 0; i < 40; ++i)
    train.push_back(route_frame(77, i, 0, static_cast<std::uint64_t>(i)));
  const fabmap::FabMapModel model = fabmap::train_fabmap_model(train, cfg);
  const std::size_t n = 20;
  std::vector<WordCounts> map_words, query_words;
  for (std::size_t i = 0; i < n; ++i) {
    map_words.push_back(model.describe(route_frame(5, static_cast<int>(i), 0, 1)));
    query_words.push_back(model.describe(route_frame(5, static_cast<int>(i), 3, 2)));
  }
  const Map map = descriptor_map(n);
  const MethodRun run = run_fabmap_words(map, map_words, query_words, model, cfg, 5);
  std::size_t right = 0;
  for (std::size_t q = 0; q < n; ++q) {
    right += run.best[q].match.frame == q;
    EXPECT_LE(run.ranked[q].size(), 5u);
    EXPECT_EQ(run.ranked[q][0].ref, run.best[q].match);
    for (std::size_t r = 1; r < run.ranked[q].size(); ++r)
      EXPECT_LE(run.ranked[q][r - 1].score, run.ranked[q][r].score);
  }
  EXPECT_GE(right, n * 3 / 4);
  // The cost matrix holds the same -log p as the ranked lists.
  const std::vector<float> costs = fabmap_cost_matrix(map, map_words, query_words, model, cfg);
  ASSERT_EQ(costs.size(), n * n);
  for (std::size_t q = 0; q < n; ++q)
    EXPECT_NEAR(costs[q * n + run.best[q].match.frame], run.best[q].score,
                1e-4 * (1 + run.best[q].score));
  // The graph search runs on those costs (Localizer over MatrixCosts).
  {
    Localizer loc(fabmap_matrix_costs(map, map_words, query_words, model, cfg), LocalizerConfig{});
    std::size_t near = 0;
    for (std::size_t q = 0; q < n; ++q) {
      const LocalizeResult r = loc.localize_next_row();
      near += r.matched && r.match.frame + 1 >= q && r.match.frame <= q + 1;
    }
    EXPECT_GE(near, n / 2);
  }
  // Grouped by 5: 4 places; each query answers the frame at its offset in its block.
  cfg.grouping.size = 5;
  cfg.grouping.min_count = 2;
  FabMapRunStats stats;
  const MethodRun grouped = run_fabmap_words(map, map_words, query_words, model, cfg, 20, &stats);
  EXPECT_EQ(stats.places, 4u);
  std::size_t gright = 0;
  for (std::size_t q = 0; q < n; ++q) {
    gright += grouped.best[q].match.frame == q;
    EXPECT_EQ(grouped.best[q].match.frame % 5, q % 5);
    EXPECT_EQ(grouped.ranked[q].size(), 4u);
  }
  EXPECT_GE(gright, n * 3 / 4);
  // The motion model keeps the grouped answers (the route runs forward).
  cfg.motion = true;
  const MethodRun motion = run_fabmap_words(map, map_words, query_words, model, cfg, 20);
  std::size_t mright = 0;
  for (std::size_t q = 0; q < n; ++q) mright += motion.best[q].match.frame == q;
  EXPECT_GE(mright, gright);
  cfg.motion = false;
  const std::vector<float> gcosts = fabmap_cost_matrix(map, map_words, query_words, model, cfg);
  for (std::size_t j = 0; j < 5; ++j)
    EXPECT_EQ(gcosts[7 * n + j], gcosts[5 * n + 4 - j]);  // one block, one place
}

}  // namespace
}  // namespace seqloc

namespace seqloc {
namespace {

TEST(FabMapCli, TrainAndEvalAsAUserRunsThem) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.path() / "train");
  std::filesystem::create_directories(dir.path() / "ref");
  std::filesystem::create_directories(dir.path() / "query");
  char name[64];
  for (int i = 0; i < 12; ++i) {
    std::snprintf(name, sizeof name, "%04d.png", i);
    cv::imwrite((dir.path() / "train" / name).string(),
                route_frame(9, i, 0, static_cast<std::uint64_t>(i)));
    cv::imwrite((dir.path() / "ref" / name).string(), route_frame(4, i, 0, 1));
    cv::imwrite((dir.path() / "query" / name).string(), route_frame(4, i, 2, 2));
  }
  std::ofstream(dir.file("c.yaml")) << config_text("kaze", "", 100);
  const auto train =
      test::run_seqloc("fabmap train --images train --config c.yaml --out m.fabmap", dir);
  ASSERT_EQ(train.code, 0) << train.out;
  EXPECT_NE(train.out.find("100 words"), std::string::npos) << train.out;
  const std::string cfg = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
  const auto map =
      test::run_seqloc("build-map --config " + cfg + " --drive ref=ref --out cmap", dir);
  ASSERT_EQ(map.code, 0) << map.out;
  const auto eval = test::run_seqloc(
      "fabmap eval --model m.fabmap --map cmap --query query --config c.yaml --gt align:0 "
      "--answers a.csv --matrix costs.npy",
      dir);
  ASSERT_EQ(eval.code, 0) << eval.out;
  EXPECT_NE(eval.out.find("R@1"), std::string::npos) << eval.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("costs.npy")));
  // run_fabmap on the map's own image paths gives the answers the command wrote.
  {
    const fabmap::FabMapConfig c = fabmap::load_fabmap_config(dir.file("c.yaml"));
    const fabmap::FabMapModel model = fabmap::FabMapModel::load(dir.file("m.fabmap"), &c);
    const Map loaded = load_map(dir.file("cmap"));
    FabMapRunStats stats;
    std::istringstream no_input;
    const auto queries = open_query_stream(dir.file("query"), no_input);
    const MethodRun run = run_fabmap(loaded, *queries, model, c, 20, &stats);
    EXPECT_EQ(stats.places, 12u);
    std::ifstream answers(dir.file("a.csv"));
    std::string line;
    std::getline(answers, line);
    std::size_t q = 0;
    while (std::getline(answers, line)) {
      // query,sequence,frame,score,correct
      const auto c1 = line.find(','), c2 = line.find(',', c1 + 1), c3 = line.find(',', c2 + 1);
      ASSERT_LT(q, run.best.size());
      EXPECT_EQ(std::to_string(run.best[q].match.frame), line.substr(c2 + 1, c3 - c2 - 1));
      ++q;
    }
    EXPECT_EQ(q, 12u);
  }
  // Videos as the map's drive and the query: fabmap eval reads their frames (the map's by
  // frame number, --every 2) and answers as on PNG folders of the same decoded frames.
  {
    for (const char* v : {"ref", "query"}) {
      cv::VideoWriter w(dir.file(std::string(v) + ".avi"),
                        cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(128, 96));
      ASSERT_TRUE(w.isOpened());
      for (int i = 0; i < 12; ++i) w.write(route_frame(4, i, std::string(v) == "ref" ? 0 : 2, 1));
    }
    std::filesystem::create_directories(dir.path() / "vref");
    std::filesystem::create_directories(dir.path() / "vquery");
    for (const char* v : {"ref", "query"}) {
      cv::VideoCapture cap(dir.file(std::string(v) + ".avi"), cv::CAP_FFMPEG);
      ASSERT_TRUE(cap.isOpened());
      cv::Mat img;
      for (int i = 0; cap.read(img); ++i) {
        if (std::string(v) == "ref" && i % 2 != 0) continue;  // the map keeps every 2nd frame
        std::snprintf(name, sizeof name, "%04d.png", i);
        cv::imwrite((dir.path() / (std::string("v") + v) / name).string(), img);
      }
    }
    ASSERT_EQ(test::run_seqloc(
                  "build-map --config " + cfg + " --drive ref=ref.avi --every 2 --out vmap", dir)
                  .code,
              0);
    ASSERT_EQ(
        test::run_seqloc("build-map --config " + cfg + " --drive ref=vref --out pmap", dir).code,
        0);
    const std::string fe = "fabmap eval --model m.fabmap --config c.yaml --gt align:0 ";
    const auto v = test::run_seqloc(fe + "--map vmap --query query.avi --answers va.csv", dir);
    ASSERT_EQ(v.code, 0) << v.out;
    const auto f = test::run_seqloc(fe + "--map pmap --query vquery --answers pa.csv", dir);
    ASSERT_EQ(f.code, 0) << f.out;
    EXPECT_GT(test::slurp(dir.file("pa.csv")).size(), 12u * 8);
    EXPECT_EQ(test::slurp(dir.file("va.csv")), test::slurp(dir.file("pa.csv")));
  }
  // Too many words for the training images: a clear error, exit 1, no model written.
  std::ofstream(dir.file("big.yaml")) << config_text("kaze", "", 100000);
  const auto big =
      test::run_seqloc("fabmap train --images train --config big.yaml --out big.fabmap", dir);
  EXPECT_EQ(big.code, 1);
  EXPECT_NE(big.out.find("100000 words"), std::string::npos) << big.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("big.fabmap")));
  // A model of another feature type than the config's: refused, naming the model.
  std::ofstream(dir.file("orb.yaml")) << config_text("orb", "", 100);
  const auto orb = test::run_seqloc(
      "fabmap eval --model m.fabmap --map cmap --query query --config orb.yaml --gt align:0", dir);
  EXPECT_EQ(orb.code, 1);
  EXPECT_NE(orb.out.find("m.fabmap"), std::string::npos) << orb.out;
}

}  // namespace
}  // namespace seqloc
