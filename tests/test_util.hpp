#pragma once
// Small helpers shared by the tests: a temporary folder that removes itself, and a
// seeded random image.
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"
#include "maps/map.hpp"

namespace seqloc::test {

// A route of coloured blobs (the FAB-MAP tests' drives): frame i is the 128 x 96 window at
// x = 24 i of a strip `frames` windows long (consecutive frames overlap, as along a drive),
// `shift` pixels further, with seeded noise; `route` seeds the blobs, width / `density`
// of them.
inline cv::Mat route_frame(std::uint64_t route, int frames, int density, int i, int shift,
                           std::uint64_t noise_seed) {
  const int width = 24 * frames + 256;
  cv::Mat strip(96, width, CV_8UC3, cv::Scalar(40, 40, 40));
  std::mt19937_64 rng(route);
  for (int k = 0; k < width / density; ++k) {
    const int x = static_cast<int>(rng() % static_cast<std::uint64_t>(width)),
              y = static_cast<int>(rng() % 96);
    const int r = 2 + static_cast<int>(rng() % 6);
    cv::circle(strip, {x, y}, r,
               cv::Scalar(static_cast<double>(rng() % 256), static_cast<double>(rng() % 256),
                          static_cast<double>(rng() % 256)),
               -1);
  }
  cv::Mat img = strip(cv::Rect(24 * i + shift + 64, 0, 128, 96)).clone();
  cv::Mat n(img.size(), img.type());
  cv::RNG(noise_seed).fill(n, cv::RNG::NORMAL, 0, 4);
  return img + n;
}

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("seqloc-test-" + std::to_string(rd()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline cv::Mat random_image(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

inline std::string shared_dir() { return SEQLOC_SHARED_DIR; }

// The message of the seqloc::Error that `f` throws, or "(no error)".
inline std::string error_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Seeded random binary codes of any length; bits past the code's length stay zero.
inline DescriptorMatrix random_codes(std::size_t rows, std::size_t bits, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  DescriptorMatrix m = DescriptorMatrix::binary(rows, bits);
  const std::size_t words = m.words_per_row();
  const std::uint64_t last_mask = bits % 64 == 0 ? ~0ULL : (1ULL << (bits % 64)) - 1;
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint64_t* c = m.mutable_code(r);
    for (std::size_t w = 0; w < words; ++w) c[w] = rng();
    c[words - 1] &= last_mask;
  }
  return m;
}

// A whole file as bytes ("" when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `seqloc ARGS` in `dir` with no standard input; the exit code and everything it
// printed (stdout and stderr together).
struct CommandRun {
  int code;
  std::string out;
};
inline CommandRun run_seqloc(const std::string& args, const TempDir& dir) {
  const std::string log = dir.file("log.txt");
  const std::string cmd = "cd '" + dir.path().string() + "' && '" + std::string(SEQLOC_BINARY) +
                          "' " + args + " > '" + log + "' 2>&1 < /dev/null";
  const int status = std::system(cmd.c_str());
  return {WEXITSTATUS(status), slurp(log)};
}

// Rows of unit-length Gaussian vectors (float descriptors of the index tests).
inline DescriptorMatrix unit_vectors(std::size_t rows, std::size_t dims, std::uint64_t seed) {
  DescriptorMatrix m = DescriptorMatrix::floats(rows, dims);
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0, 1);
  for (std::size_t r = 0; r < rows; ++r) {
    float s = 0;
    for (std::size_t d = 0; d < dims; ++d) s += (m.mutable_vec(r)[d] = g(rng)) * m.vec(r)[d];
    for (std::size_t d = 0; d < dims; ++d) m.mutable_vec(r)[d] /= std::sqrt(s);
  }
  return m;
}

// A one-sequence map ("drive") of float descriptors computed elsewhere (spec "external").
inline Map vector_map(const DescriptorMatrix& m) {
  DescriptorSpec spec;
  spec.method = "external";
  spec.kind = DescriptorKind::Float;
  spec.dims = m.dims();
  Map map(spec);
  SequenceParts parts;
  parts.name = "drive";
  parts.descriptors = m.clone();
  map.add_sequence(Sequence(std::move(parts)));
  return map;
}

// An empty map of binary codes computed elsewhere (spec "external").
inline Map binary_map(std::size_t bits) {
  DescriptorSpec spec;
  spec.method = "external";
  spec.kind = DescriptorKind::Binary;
  spec.dims = bits;
  return Map(spec);
}

// The first sequence's `descriptors:` entry in a manifest's text (up to `frames_file:`), to
// move a descriptor file's entry from one manifest to another.
inline std::string descriptors_entry(const std::string& manifest) {
  const auto a = manifest.find("descriptors:");
  return manifest.substr(a, manifest.find("frames_file:", a) - a);
}

// Names of the temporary (.tmp-*) and replaced (.old-*) save folders left in `parent`.
inline std::vector<std::string> save_leftovers(const std::filesystem::path& parent) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(parent)) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp-") != std::string::npos || n.find(".old-") != std::string::npos)
      out.push_back(n);
  }
  return out;
}

}  // namespace seqloc::test
