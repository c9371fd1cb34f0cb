#include "fabmap/vocabulary.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <string_view>

#include <opencv2/core/persistence.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>

#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/file_input.hpp"
#include "io/npy.hpp"

namespace seqloc {

// ---- versioned FileStorage documents ---------------------------------------------------

void save_fs_document(const std::string& path, const std::string& format, int version,
                      const std::function<void(cv::FileStorage&)>& write_body) {
  std::string text;
  try {
    cv::FileStorage fs(
        ".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "format" << format << "format_version" << version;
    write_body(fs);
    fs << "end" << 1;
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw make_error(path, "cannot encode " + format + ": " + e.what());
  }
  write_file_atomically(path, text);
}

namespace {

bool is_number_char(char c) {
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
}
bool is_word_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '+' || c == '.' || c == '/';
}

// A value after "key: " or "- " as OpenCV's writer puts it: a number or plain word
// (".Inf", "kaze", "5.0e-04"), a double-quoted string without quotes or escapes in it,
// the matrix tag, or the start of a flow list of numbers ("[ 1, 2,", "[]").
bool is_writer_value(std::string_view v) {
  if (v.empty()) return false;
  if (v == "!!opencv-matrix") return true;
  if (v.front() == '"') {
    if (v.size() < 2 || v.back() != '"') return false;
    for (char c : v.substr(1, v.size() - 2))
      if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20) return false;
    return true;
  }
  if (v.front() == '[') {
    for (char c : v.substr(1))
      if (!is_number_char(c) && c != ',' && c != ' ' && c != ']' && c != 'I' && c != 'n' &&
          c != 'f' && c != 'N' && c != 'a')
        return false;
    return true;
  }
  for (char c : v)
    if (!is_word_char(c)) return false;
  return true;
}

// OpenCV 4.6's YAML reader loops forever on some malformed text (found by fuzzing: a key
// at a lower indent without its colon, a plain scalar over two lines, a "----" line), so
// cv::FileStorage sees only text shaped as its own writer shapes it, line by line:
//   "%YAML:1.0" and "---" first; then "key:" or "key: value" (keys [A-Za-z_][A-Za-z0-9_]*),
//   "-" or "- value" (a list item), or a continuation of a flow list of numbers,
// with values as is_writer_value says. Hand-written because no library checks "what this
// writer writes": yaml-cpp accepts texts OpenCV hangs on (and itself never ends on some
// garbage when asked for every document); a pass over the bytes costs ~1% of the parse.
void check_writer_shape(std::string_view text, const std::string& path, const std::string& format) {
  std::size_t line_no = 0;
  bool in_list = false;  // inside a flow list "[ ..." not yet closed
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    auto bad = [&](const char* why) {
      throw make_error(path + ":" + std::to_string(line_no),
                       std::string("not a ") + format + " file as seqloc writes them (" + why + ")");
    };
    if (line_no == 1) {
      if (line != "%YAML:1.0") bad("the first line must be %YAML:1.0");
      continue;
    }
    if (line_no == 2) {
      if (line != "---") bad("the second line must be ---");
      continue;
    }
    std::size_t indent = 0;
    while (indent < line.size() && line[indent] == ' ') ++indent;
    std::string_view rest = line.substr(indent);
    if (rest.empty()) continue;
    if (in_list) {
      if (indent == 0) bad("a list of numbers continues without indentation");
      for (char c : rest)
        if (!is_number_char(c) && c != ',' && c != ' ' && c != ']' && c != 'I' && c != 'n' &&
            c != 'f' && c != 'N' && c != 'a')
          bad("not a number in a list of numbers");
      in_list = rest.find(']') == std::string_view::npos;
      continue;
    }
    std::string_view value;
    if (rest.front() == '-' && (rest.size() == 1 || rest[1] == ' ')) {
      if (rest.size() > 1) {
        value = rest.substr(2);
        if (!is_writer_value(value)) bad("an unexpected list item");
      }
    } else {
      std::size_t k = 0;
      while (k < rest.size() && (is_word_char(rest[k]) && rest[k] != '-' && rest[k] != '+' &&
                                 rest[k] != '.' && rest[k] != '/'))
        ++k;
      if (k == 0 || (rest[0] >= '0' && rest[0] <= '9') || k >= rest.size() || rest[k] != ':')
        bad("expected 'key:'");
      if (k + 1 < rest.size()) {
        if (rest[k + 1] != ' ') bad("expected a space after 'key:'");
        value = rest.substr(k + 2);
        if (!is_writer_value(value)) bad("an unexpected value");
      }
    }
    if (!value.empty() && value.front() == '[') in_list = value.find(']') == std::string_view::npos;
  }
  if (line_no < 3) throw make_error(path, "not a " + format + " file (no content)");
  if (in_list) throw make_error(path, "not a " + format + " file (truncated in a list)");
}

}  // namespace

cv::FileStorage open_fs_document(const std::string& path, const std::string& format, int version) {
  require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw make_error(path, "cannot open " + format + " file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  if (text.empty()) throw make_error(path, "empty file (expected a " + format + " document)");
  check_writer_shape(text, path, format);
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw make_error(path,
                     "not a readable " + format + " document (corrupt or truncated): " + e.err);
  } catch (const std::length_error&) {
    // OpenCV's parser sizes strings from the text it reads (found by fuzzing).
    throw make_error(path, "not a readable " + format + " document (corrupt or truncated)");
  }
  if (!fs.isOpened()) throw make_error(path, "not a readable " + format + " document");
  // Lookups on a document that is not a mapping throw cv::Exception (found by fuzzing).
  if (!fs.root().isMap()) throw make_error(path, "not a " + format + " file (not a mapping)");
  try {
    const cv::FileNode f = fs["format"];
    if (!f.isString() || static_cast<std::string>(f) != format)
      throw make_error(path, "not a " + format + " file (format field missing or different)");
    const cv::FileNode v = fs["format_version"];
    if (!v.isInt()) throw make_error(path, "missing format_version");
    if (static_cast<int>(v) != version)
      throw make_error(path, "format_version " + std::to_string(static_cast<int>(v)) +
                                 ", this build reads version " + std::to_string(version));
    const cv::FileNode end = fs["end"];
    if (!end.isInt() || static_cast<int>(end) != 1)
      throw make_error(path, "end marker missing: the file is truncated or corrupt");
  } catch (const cv::Exception& e) {
    throw make_error(path, "not a readable " + format + " document: " + e.err);
  }
  return fs;
}

// ---- lookup and config -----------------------------------------------------------------

std::string to_string(WordLookup lookup) {
  return lookup == WordLookup::Exact ? "exact" : "kdtree";
}

WordLookup parse_word_lookup(const std::string& text, const std::string& where) {
  if (text == "exact") return WordLookup::Exact;
  if (text == "kdtree") return WordLookup::KdTree;
  throw make_error(where, "unknown word lookup '" + text + "' (known: exact, kdtree)");
}

void VocabularyTrainConfig::validate(LocalFeatureType type, const std::string& where) const {
  if (words < 2) throw make_error(where + ".words", "must be at least 2");
  if (iterations < 1) throw make_error(where + ".iterations", "must be at least 1");
  if (lookup == WordLookup::KdTree && is_binary(type))
    throw make_error(where + ".lookup", "kdtree needs float features (kaze, akaze); use exact");
  if (kdtree_trees < 1 || kdtree_checks < 1)
    throw make_error(where, "kd-tree trees and checks must be at least 1");
}

// ---- k-majority ------------------------------------------------------------------------

namespace {

int hamming_bytes(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int d = 0;
  int i = 0;
  for (; i + 8 <= bytes; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return d;
}

// A seeded choice of `n` of `total` indices (partial Fisher-Yates with mt19937_64 and
// plain modulo: the same on every standard library, unlike std::uniform_int_distribution).
std::vector<std::size_t> seeded_sample(std::size_t total, std::size_t n, std::uint64_t seed) {
  std::vector<std::size_t> idx(total);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n && i < total; ++i) {
    const std::size_t j = i + static_cast<std::size_t>(rng() % (total - i));
    std::swap(idx[i], idx[j]);
  }
  idx.resize(std::min(n, total));
  return idx;
}

}  // namespace

cv::Mat k_majority(const cv::Mat& rows, std::size_t k, int iterations, std::uint64_t seed,
                   std::vector<int>* labels_out) {
  if (rows.type() != CV_8UC1 || rows.empty())
    throw make_error("k-majority", "expected binary descriptors (8-bit rows)");
  if (k < 1) throw make_error("k-majority", "k must be at least 1");
  const int bytes = rows.cols;
  const std::size_t n = static_cast<std::size_t>(rows.rows);
  // Initial centres by k-means++ seeding (Arthur and Vassilvitskii): the first a seeded
  // random row, each next one a row drawn with probability proportional to its squared
  // Hamming distance to the nearest centre so far (so centres are distinct rows).
  cv::Mat centres(0, bytes, CV_8U);
  {
    std::mt19937_64 rng(seed);
    auto uniform01 = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
    std::vector<double> d2(n, std::numeric_limits<double>::infinity());
    std::size_t pick = static_cast<std::size_t>(rng() % n);
    for (;;) {
      centres.push_back(rows.row(static_cast<int>(pick)));
      if (static_cast<std::size_t>(centres.rows) == k) break;
      const std::uint8_t* c = centres.ptr<std::uint8_t>(centres.rows - 1);
      double total = 0;
      for (std::size_t r = 0; r < n; ++r) {
        const double d = hamming_bytes(rows.ptr<std::uint8_t>(static_cast<int>(r)), c, bytes);
        d2[r] = std::min(d2[r], d * d);
        total += d2[r];
      }
      if (total == 0) break;  // every row is a centre already
      double x = uniform01() * total;
      pick = n - 1;
      for (std::size_t r = 0; r < n; ++r) {
        if (d2[r] > 0 && x < d2[r]) {
          pick = r;
          break;
        }
        x -= d2[r];
      }
      while (d2[pick] == 0) --pick;  // rounding at the end: the last row with weight
    }
  }
  if (static_cast<std::size_t>(centres.rows) < k)
    throw make_error("k-majority", "only " + std::to_string(centres.rows) +
                                       " distinct descriptors for " + std::to_string(k) + " words");
  std::vector<int> labels(n, -1);
  std::vector<std::uint32_t> ones(static_cast<std::size_t>(bytes) * 8);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (std::size_t r = 0; r < n; ++r) {
      const std::uint8_t* row = rows.ptr<std::uint8_t>(static_cast<int>(r));
      int best = 0, best_d = std::numeric_limits<int>::max();
      for (int c = 0; c < centres.rows; ++c) {
        const int d = hamming_bytes(row, centres.ptr<std::uint8_t>(c), bytes);
        if (d < best_d) best_d = d, best = c;
      }
      if (labels[r] != best) labels[r] = best, changed = true;
    }
    if (!changed) break;
    for (int c = 0; c < centres.rows; ++c) {
      std::fill(ones.begin(), ones.end(), 0u);
      std::size_t members = 0;
      for (std::size_t r = 0; r < n; ++r) {
        if (labels[r] != c) continue;
        ++members;
        const std::uint8_t* row = rows.ptr<std::uint8_t>(static_cast<int>(r));
        for (int b = 0; b < bytes * 8; ++b)
          ones[static_cast<std::size_t>(b)] += (row[b / 8] >> (b % 8)) & 1u;
      }
      if (members == 0) continue;
      std::uint8_t* cen = centres.ptr<std::uint8_t>(c);
      for (int b = 0; b < bytes * 8; ++b) {
        const std::size_t twice = 2 * static_cast<std::size_t>(ones[static_cast<std::size_t>(b)]);
        if (twice == members) continue;  // tie: keep the centre's bit
        const std::uint8_t mask = static_cast<std::uint8_t>(1u << (b % 8));
        if (twice > members)
          cen[b / 8] |= mask;
        else
          cen[b / 8] &= static_cast<std::uint8_t>(~mask);
      }
    }
  }
  if (labels_out) *labels_out = labels;
  return centres;
}

// ---- Vocabulary ------------------------------------------------------------------------

Vocabulary::Vocabulary(LocalFeatureType type, cv::Mat centres, WordLookup lookup, int trees,
                       int checks, std::uint64_t seed)
    : type_(type),
      centres_(std::move(centres)),
      lookup_(lookup),
      trees_(trees),
      checks_(checks),
      seed_(seed) {
  const int want = is_binary(type) ? CV_8UC1 : CV_32FC1;
  if (centres_.empty() || centres_.type() != want || centres_.cols != descriptor_length(type))
    throw make_error("vocabulary", "centres do not match feature type " + to_string(type));
  if (lookup_ == WordLookup::KdTree && is_binary(type))
    throw make_error("vocabulary", "kdtree lookup needs float features");
  build_index();
}

void Vocabulary::build_index() {
  index_.reset();
  if (lookup_ != WordLookup::KdTree) return;
  // FLANN's randomised trees draw from std::rand (and OpenCV's RNG in places): seed both
  // right before the build so a vocabulary gives the same trees, hence words, every run.
  cvflann::seed_random(static_cast<unsigned>(seed_));
  cv::theRNG().state = seed_;
  auto index = std::make_shared<cv::flann::Index>(centres_, cv::flann::KDTreeIndexParams(trees_),
                                                  cvflann::FLANN_DIST_L2);
  index_ = index;
}

Vocabulary Vocabulary::train(const cv::Mat& descriptors, LocalFeatureType type,
                             const VocabularyTrainConfig& config) {
  config.validate(type, "vocabulary");
  const int want = is_binary(type) ? CV_8UC1 : CV_32FC1;
  if (descriptors.type() != want || descriptors.cols != descriptor_length(type))
    throw make_error("vocabulary", "training descriptors are not " + to_string(type) + " rows");
  if (static_cast<std::size_t>(descriptors.rows) < config.words)
    throw make_error("vocabulary", std::to_string(descriptors.rows) + " training descriptors for " +
                                       std::to_string(config.words) +
                                       " words: train on more images or ask for fewer words");
  cv::Mat data = descriptors;
  if (config.max_descriptors > 0 &&
      static_cast<std::size_t>(descriptors.rows) > config.max_descriptors) {
    std::vector<std::size_t> pick = seeded_sample(static_cast<std::size_t>(descriptors.rows),
                                                  config.max_descriptors, config.seed);
    std::sort(pick.begin(), pick.end());
    data = cv::Mat(static_cast<int>(pick.size()), descriptors.cols, descriptors.type());
    for (std::size_t i = 0; i < pick.size(); ++i)
      descriptors.row(static_cast<int>(pick[i])).copyTo(data.row(static_cast<int>(i)));
  }
  cv::Mat centres;
  if (is_binary(type)) {
    centres = k_majority(data, config.words, config.iterations, config.seed);
  } else {
    cv::theRNG().state = config.seed;  // cv::kmeans draws its k-means++ seeds from theRNG
    cv::Mat labels;
    cv::kmeans(data, static_cast<int>(config.words), labels,
               cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS,
                                config.iterations, 1e-4),
               1, cv::KMEANS_PP_CENTERS, centres);
  }
  return Vocabulary(type, centres, config.lookup, config.kdtree_trees, config.kdtree_checks,
                    config.seed);
}

std::vector<std::uint32_t> Vocabulary::exact_words_of(const cv::Mat& descriptors) const {
  std::vector<std::uint32_t> words(static_cast<std::size_t>(descriptors.rows), 0);
  if (descriptors.rows == 0) return words;
  if (descriptors.type() != centres_.type() || descriptors.cols != centres_.cols)
    throw make_error("vocabulary", "descriptors are not " + to_string(type_) + " rows");
  cv::BFMatcher matcher(is_binary(type_) ? cv::NORM_HAMMING : cv::NORM_L2);
  std::vector<cv::DMatch> matches;
  matcher.match(descriptors, centres_, matches);
  for (const cv::DMatch& m : matches)
    words[static_cast<std::size_t>(m.queryIdx)] = static_cast<std::uint32_t>(m.trainIdx);
  return words;
}

std::vector<std::uint32_t> Vocabulary::words_of(const cv::Mat& descriptors) const {
  if (lookup_ == WordLookup::Exact || descriptors.rows == 0) return exact_words_of(descriptors);
  if (descriptors.type() != centres_.type() || descriptors.cols != centres_.cols)
    throw make_error("vocabulary", "descriptors are not " + to_string(type_) + " rows");
  auto* index = static_cast<cv::flann::Index*>(index_.get());
  cv::Mat idx, dist;
  index->knnSearch(descriptors, idx, dist, 1, cv::flann::SearchParams(checks_));
  std::vector<std::uint32_t> words(static_cast<std::size_t>(descriptors.rows));
  for (int r = 0; r < descriptors.rows; ++r)
    words[static_cast<std::size_t>(r)] = static_cast<std::uint32_t>(idx.at<int>(r, 0));
  return words;
}

void Vocabulary::write(cv::FileStorage& fs) const {
  fs << "{"
     << "feature_type" << to_string(type_) << "lookup" << to_string(lookup_) << "kdtree_trees"
     << trees_ << "kdtree_checks" << checks_ << "seed" << std::to_string(seed_) << "centres"
     << centres_ << "}";
}

Vocabulary Vocabulary::read(const cv::FileNode& node, const std::string& where,
                            LocalFeatureType expected) {
  if (!node.isMap()) throw make_error(where, "missing vocabulary");
  const cv::FileNode ft = node["feature_type"];
  if (!ft.isString()) throw make_error(where, "vocabulary without feature_type");
  const LocalFeatureType type = parse_local_feature_type(static_cast<std::string>(ft), where);
  if (type != expected)
    throw make_error(where, "vocabulary of feature type '" + to_string(type) +
                                "', the config asks for '" + to_string(expected) + "'");
  try {
    const WordLookup lookup = parse_word_lookup(static_cast<std::string>(node["lookup"]), where);
    cv::Mat centres;
    node["centres"] >> centres;
    const std::uint64_t seed = std::stoull(static_cast<std::string>(node["seed"]));
    return Vocabulary(type, centres, lookup, static_cast<int>(node["kdtree_trees"]),
                      static_cast<int>(node["kdtree_checks"]), seed);
  } catch (const cv::Exception& e) {
    throw make_error(where, std::string("corrupt vocabulary: ") + e.err);
  } catch (const std::logic_error&) {
    throw make_error(where, "corrupt vocabulary (seed)");
  } catch (const Error& e) {
    throw make_error(where, e.what());
  }
}

void Vocabulary::save(const std::string& path) const {
  save_fs_document(path, "seqloc-vocabulary", 1, [&](cv::FileStorage& fs) {
    fs << "vocabulary";
    write(fs);
  });
}

Vocabulary Vocabulary::load(const std::string& path, LocalFeatureType expected) {
  cv::FileStorage fs = open_fs_document(path, "seqloc-vocabulary", 1);
  return read(fs["vocabulary"], path, expected);
}

}  // namespace seqloc
