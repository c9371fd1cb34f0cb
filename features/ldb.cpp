#include "features/ldb.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

constexpr int kSize = 64;
constexpr int kWindow = 60;
constexpr int kWindowOrigin = 3;  // window centred on (33, 33): image pixels 3..62
constexpr int kLevels[] = {2, 3, 4, 5};
constexpr int kCells = 4 + 9 + 16 + 25;

// One comparison of the full string: feature a > feature b, features indexed as
// cell * 3 + {0: intensity, 1: dx, 2: dy} over the 54 cells of all levels.
struct BitTest {
  std::uint8_t a, b;
};

const std::array<BitTest, kLdbFullBits>& full_tests() {
  static const std::array<BitTest, kLdbFullBits> tests = [] {
    std::array<BitTest, kLdbFullBits> t{};
    std::size_t k = 0;
    int first_cell = 0;
    for (int n : kLevels) {
      const int cells = n * n;
      for (int i = 0; i < cells; ++i)
        for (int j = i + 1; j < cells; ++j)
          for (int f = 0; f < 3; ++f)
            t[k++] = {static_cast<std::uint8_t>((first_cell + i) * 3 + f),
                      static_cast<std::uint8_t>((first_cell + j) * 3 + f)};
      first_cell += cells;
    }
    return t;
  }();
  return tests;
}

// Cell features of the blurred 64x64 image: [I, dx, dy] per cell, levels in order.
void cell_features(const cv::Mat& grey8, std::array<int, kCells * 3>& feat) {
  if (grey8.empty()) throw Error("LDB: image is empty");
  if (grey8.type() != CV_8UC1) throw Error("LDB: need an 8-bit single-channel image");
  thread_local cv::Mat resized, blurred, integral;
  const cv::Mat* src = &grey8;
  if (grey8.cols != kSize || grey8.rows != kSize) {
    cv::resize(grey8, resized, cv::Size(kSize, kSize), 0, 0, cv::INTER_LINEAR);
    src = &resized;
  }
  cv::GaussianBlur(*src, blurred, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
  cv::integral(blurred(cv::Rect(kWindowOrigin, kWindowOrigin, kWindow, kWindow)), integral, CV_32S);
  // integral is (kWindow+1)^2; sum over window pixels [x0, x1) x [y0, y1).
  auto box = [&](int x0, int y0, int x1, int y1) {
    const int* top = integral.ptr<int>(y0);
    const int* bot = integral.ptr<int>(y1);
    return bot[x1] - bot[x0] - top[x1] + top[x0];
  };
  int cell = 0;
  for (int n : kLevels) {
    const int s = kWindow / n;
    const int w = s - 1;
    const int h = w / 2;
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c, ++cell) {
        const int x0 = 1 + c * s;
        const int y0 = 1 + r * s;
        const int sum = box(x0, y0, x0 + w, y0 + w);
        feat[cell * 3 + 0] = sum;
        feat[cell * 3 + 1] = sum - 2 * box(x0, y0, x0 + h, y0 + w);
        feat[cell * 3 + 2] = sum - 2 * box(x0, y0, x0 + w, y0 + h);
      }
    }
  }
}

}  // namespace

std::uint64_t LdbSelection::fingerprint() const {
  std::uint64_t h = 1469598103934665603ull;
  for (std::uint16_t b : bits) {
    for (int k = 0; k < 2; ++k) {
      h ^= (b >> (8 * k)) & 0xffu;
      h *= 1099511628211ull;
    }
  }
  return h;
}

LdbSelection make_ldb_selection(std::string name, std::vector<std::uint16_t> bits,
                                const std::string& where) {
  if (bits.empty()) throw make_error(where, "a selection needs at least one bit");
  std::vector<bool> seen(kLdbFullBits, false);
  for (std::size_t k = 0; k < bits.size(); ++k) {
    if (bits[k] >= kLdbFullBits)
      throw make_error(where, "bit index " + std::to_string(bits[k]) + " at position " +
                                  std::to_string(k) + " is out of range (0.." +
                                  std::to_string(kLdbFullBits - 1) + ")");
    if (seen[bits[k]])
      throw make_error(where, "bit index " + std::to_string(bits[k]) + " is listed twice");
    seen[bits[k]] = true;
  }
  if (name.empty()) throw make_error(where, "a selection needs a name");
  return LdbSelection{std::move(name), std::move(bits)};
}

LdbSelection full_ldb_selection() {
  std::vector<std::uint16_t> bits(kLdbFullBits);
  std::iota(bits.begin(), bits.end(), std::uint16_t{0});
  return LdbSelection{"full", std::move(bits)};
}

LdbSelection default_ldb_selection() {
  std::vector<std::uint16_t> bits(256);
  for (std::size_t k = 0; k < bits.size(); ++k)
    bits[k] = static_cast<std::uint16_t>(k * kLdbFullBits / 256);
  return LdbSelection{"even256", std::move(bits)};
}

LdbSelection learn_ldb_selection(const DescriptorMatrix& full_codes, std::size_t count,
                                 double max_correlation) {
  if (!full_codes.is_binary() || full_codes.dims() != kLdbFullBits)
    throw Error("learning an LDB selection needs full 1386-bit codes");
  const std::size_t n = full_codes.rows();
  if (n < 2)
    throw Error("learning an LDB selection needs at least 2 images, got " + std::to_string(n));
  if (count == 0 || count > kLdbFullBits)
    throw Error("selection size must be in 1.." + std::to_string(kLdbFullBits));
  // Columns as bitsets over images, so a pair's co-occurrence is one popcount pass.
  const std::size_t words = (n + 63) / 64;
  std::vector<std::uint64_t> columns(kLdbFullBits * words, 0);
  std::vector<double> mean(kLdbFullBits, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t* code = full_codes.code(i);
    for (std::size_t b = 0; b < kLdbFullBits; ++b) {
      if ((code[b / 64] >> (b % 64)) & 1u) {
        columns[b * words + i / 64] |= std::uint64_t{1} << (i % 64);
        mean[b] += 1.0;
      }
    }
  }
  for (double& m : mean) m /= static_cast<double>(n);
  std::vector<std::uint16_t> order(kLdbFullBits);
  std::iota(order.begin(), order.end(), std::uint16_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::uint16_t a, std::uint16_t b) {
    return std::abs(mean[a] - 0.5) < std::abs(mean[b] - 0.5);
  });
  auto correlation = [&](std::uint16_t a, std::uint16_t b) {
    std::size_t both = 0;
    for (std::size_t w = 0; w < words; ++w)
      both += static_cast<std::size_t>(
          __builtin_popcountll(columns[a * words + w] & columns[b * words + w]));
    const double pab = static_cast<double>(both) / static_cast<double>(n);
    const double va = mean[a] * (1 - mean[a]);
    const double vb = mean[b] * (1 - mean[b]);
    if (va <= 0 || vb <= 0) return 1.0;  // a constant bit says nothing new
    return std::abs(pab - mean[a] * mean[b]) / std::sqrt(va * vb);
  };
  std::vector<std::uint16_t> chosen;
  std::vector<bool> taken(kLdbFullBits, false);
  for (double threshold = max_correlation; chosen.size() < count; threshold += 0.05) {
    for (std::uint16_t cand : order) {
      if (chosen.size() >= count) break;
      if (taken[cand]) continue;
      bool ok = threshold >= 1.0;  // past 1.0 every remaining bit qualifies
      if (!ok) {
        ok = true;
        for (std::uint16_t c : chosen) {
          if (correlation(cand, c) >= threshold) {
            ok = false;
            break;
          }
        }
      }
      if (ok) {
        chosen.push_back(cand);
        taken[cand] = true;
      }
    }
  }
  LdbSelection sel{"", std::move(chosen)};
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(sel.fingerprint()));
  sel.name = std::string("learned:") + hex;
  return sel;
}

Ldb::Ldb(LdbSelection selection) : selection_(std::move(selection)) {
  selection_ = make_ldb_selection(selection_.name, selection_.bits);
}

void Ldb::describe(const cv::Mat& grey8, std::uint64_t* out) const {
  std::array<int, kCells * 3> feat;
  cell_features(grey8, feat);
  const auto& tests = full_tests();
  const std::size_t nwords = words();
  std::fill(out, out + nwords, std::uint64_t{0});
  const std::size_t nbits = selection_.bits.size();
  for (std::size_t k = 0; k < nbits; ++k) {
    const BitTest t = tests[selection_.bits[k]];
    out[k / 64] |= static_cast<std::uint64_t>(feat[t.a] > feat[t.b]) << (k % 64);
  }
}

std::vector<bool> Ldb::full_bits(const cv::Mat& grey8) {
  std::array<int, kCells * 3> feat;
  cell_features(grey8, feat);
  const auto& tests = full_tests();
  std::vector<bool> bits(kLdbFullBits);
  for (std::size_t k = 0; k < kLdbFullBits; ++k) bits[k] = feat[tests[k].a] > feat[tests[k].b];
  return bits;
}

}  // namespace seqloc
