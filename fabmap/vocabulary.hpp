#pragma once
// A visual vocabulary for bag-of-words methods (FAB-MAP, issue 7): cluster centres of local
// descriptors (fabmap/local_features.hpp), trained by k-means (float descriptors, OpenCV's
// cv::kmeans, k-means++ seeding) or k-majority (binary descriptors: Hamming assignment,
// per-bit majority update), and the lookup of each descriptor's word.
//
// Lookup: `exact` (OpenCV's brute-force matcher; exact nearest word) or `kdtree`
// (cv::flann randomised kd-trees, float only; its random choices are seeded before every
// build, so one vocabulary gives the same words in every run). Measured on the real data
// (issue 7 report): for vocabularies of a few thousand words exact search is fast enough and
// exact, so it is the default.
//
// Files: a YAML document (OpenCV FileStorage) with format `seqloc-vocabulary`,
// format_version 1, the feature type, the lookup, the centres, and an end marker; written
// atomically. A vocabulary is refused when its feature type is not the one asked for.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "fabmap/local_features.hpp"

namespace seqloc {

// Versioned YAML documents through OpenCV's FileStorage, shared by the vocabulary and the
// FAB-MAP model: `format`, `format_version`, the caller's nodes, then `end: 1` (so a
// truncated file is always detected). Saved atomically (io/npy.hpp).
void save_fs_document(const std::string& path, const std::string& format, int version,
                      const std::function<void(cv::FileStorage&)>& write_body);
// Opens and checks format, version and end marker; throws seqloc::Error naming `path`.
cv::FileStorage open_fs_document(const std::string& path, const std::string& format, int version);

enum class WordLookup { Exact, KdTree };
std::string to_string(WordLookup lookup);
WordLookup parse_word_lookup(const std::string& text, const std::string& where);

struct VocabularyTrainConfig {
  std::size_t words = 1000;
  int iterations = 10;     // k-means / k-majority iterations at most
  std::uint64_t seed = 1;  // cv::theRNG for k-means, the initial centres of k-majority
  std::size_t max_descriptors = 100000;  // a seeded random subset when there are more (0 = all)
  WordLookup lookup = WordLookup::Exact;
  int kdtree_trees = 4, kdtree_checks = 64;
  void validate(LocalFeatureType type, const std::string& where) const;
};

// k-majority on binary rows (CV_8U, one row per descriptor): k distinct rows as initial
// centres by seeded k-means++ seeding (squared Hamming distances); each row to its nearest centre
// by Hamming (ties: lower centre); each centre bit = the majority bit of its rows (a tie keeps the
// centre's bit; a centre without rows stays); until no row changes centre or `iterations`. Throws
// when there are fewer distinct rows than k.
cv::Mat k_majority(const cv::Mat& rows, std::size_t k, int iterations, std::uint64_t seed,
                   std::vector<int>* labels = nullptr);

class Vocabulary {
 public:
  Vocabulary() = default;
  Vocabulary(LocalFeatureType type, cv::Mat centres, WordLookup lookup = WordLookup::Exact,
             int kdtree_trees = 4, int kdtree_checks = 64, std::uint64_t seed = 1);
  // Trains on `descriptors` (rows of `type`'s kind; throws with fewer than `words` rows).
  static Vocabulary train(const cv::Mat& descriptors, LocalFeatureType type,
                          const VocabularyTrainConfig& config);

  LocalFeatureType type() const { return type_; }
  WordLookup lookup() const { return lookup_; }
  std::size_t size() const { return static_cast<std::size_t>(centres_.rows); }
  const cv::Mat& centres() const { return centres_; }

  // The nearest word of every row of `descriptors` (same kind and length as the centres).
  std::vector<std::uint32_t> words_of(const cv::Mat& descriptors) const;
  // The exact nearest word of every row (the reference the kd-tree is measured against).
  std::vector<std::uint32_t> exact_words_of(const cv::Mat& descriptors) const;

  void save(const std::string& path) const;
  // Throws seqloc::Error naming `path` on a missing, truncated, corrupt or other-version
  // file, and when its feature type is not `expected`.
  static Vocabulary load(const std::string& path, LocalFeatureType expected);

  // Into / out of an open FileStorage (the FAB-MAP model embeds its vocabularies).
  void write(cv::FileStorage& fs) const;
  static Vocabulary read(const cv::FileNode& node, const std::string& where,
                         LocalFeatureType expected);

 private:
  void build_index();
  LocalFeatureType type_ = LocalFeatureType::Kaze;
  cv::Mat centres_;
  WordLookup lookup_ = WordLookup::Exact;
  int trees_ = 4, checks_ = 64;
  std::uint64_t seed_ = 1;
  std::shared_ptr<void> index_;  // cv::flann::Index when lookup_ == KdTree
};

}  // namespace seqloc
