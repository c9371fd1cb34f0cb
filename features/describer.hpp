#pragma once
// Images -> global descriptors: the configured method (LDB codes or the SeqSLAM
// thumbnail vector) on every configured channel, the per-channel descriptors stacked
// into one (paper 002), and optional grouping of n consecutive frames (paper 002).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "features/image_prep.hpp"
#include "features/ldb.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/frame_source.hpp"

namespace seqloc {

struct ThumbnailParams {
  int width = 64;
  int height = 32;
  int patch = 8;          // SeqSLAM patch normalisation block size
  bool unit_norm = true;  // scale the whole vector to unit L2 norm (for cosine / L2)
};

struct DescriptorConfig {
  std::string method = "ldb";  // "ldb" | "thumbnail"
  std::vector<ChannelSpec> channels{ChannelSpec::grey()};
  LdbSelection ldb_selection = default_ldb_selection();
  ThumbnailParams thumbnail;
  int group = 1;  // frames per place descriptor; 1 = no grouping
};

// The identity of a descriptor: everything that changes its numbers. Two descriptor
// matrices can be compared only when their specs are equal; a map records its spec.
struct DescriptorSpec {
  DescriptorKind kind = DescriptorKind::Binary;
  std::size_t dims = 0;
  std::string method;                 // "ldb", "thumbnail", or "external" (read from a file)
  std::vector<std::string> channels;  // ChannelSpec::name() of each stacked channel
  std::string ldb_selection;          // name, LDB only
  std::uint64_t ldb_fingerprint = 0;  // LdbSelection::fingerprint(), LDB only
  ThumbnailParams thumbnail;          // thumbnail only
  int group = 1;

  // Ordered key/value pairs, the form a map manifest stores and reads back.
  std::vector<std::pair<std::string, std::string>> fields() const;
  // One line for people: "ldb 256 bits (even256), channels grey, group 1".
  std::string summary() const;
  // Empty when equal; otherwise which field differs and both values.
  std::string mismatch(const DescriptorSpec& other) const;
  bool operator==(const DescriptorSpec& o) const { return mismatch(o).empty(); }
  bool operator!=(const DescriptorSpec& o) const { return !(*this == o); }
};

class Describer {
 public:
  explicit Describer(DescriptorConfig config);

  const DescriptorConfig& config() const { return config_; }
  DescriptorSpec spec() const;
  DescriptorKind kind() const;
  // Per image: bits (LDB) or floats (thumbnail), all channels stacked.
  std::size_t dims() const;

  // One image (colour or grey, 8 or 16 bit, any size) into row `row` of `out`, whose
  // kind and dims must match. Throws seqloc::Error on a bad image.
  void describe(const cv::Mat& image, DescriptorMatrix& out, std::size_t row) const;
  DescriptorMatrix describe(const cv::Mat& image) const;

  // Applies the configured frame grouping (a no-op for group 1).
  DescriptorMatrix group(const DescriptorMatrix& per_image) const;

 private:
  DescriptorConfig config_;
  Ldb ldb_;
};

struct BadImage {
  std::size_t index;
  std::string path;
  std::string problem;
};

struct DescribeOptions {
  bool skip_unreadable = false;  // default: any unreadable image is an error
  // Called with (done, total) as images finish, from worker threads but never two at once.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct DescribedImages {
  DescriptorMatrix descriptors;   // one row per image kept, in input order
  std::vector<std::size_t> kept;  // input index of each row
  std::vector<BadImage> skipped;  // only with skip_unreadable
};

// Reads and describes images on all cores: the files through the frame source
// (io/frame_source.hpp, decoded in parallel batches), described by describe_frames. Unless
// skip_unreadable, throws seqloc::Error listing every unreadable or empty image.
DescribedImages describe_images(const Describer& describer, const std::vector<std::string>& paths,
                                const DescribeOptions& options = {});

// Frames read and described a batch at a time (memory: one batch of images).
inline constexpr std::size_t kDescribeBatch = 64;
struct DescribedFrames {
  DescriptorMatrix descriptors;   // one row per frame described, in the source's order
  std::vector<std::size_t> kept;  // source_index of each row
  // Frames that could not be read or described: {source_index, name, problem}, the problem
  // without the frame's name in front.
  std::vector<BadImage> skipped;
  std::size_t frames = 0;  // frames the source gave (described + skipped)
};
// Every frame of `source` described: batches of kDescribeBatch frames read (next_batch),
// each batch described on all cores (OpenCV's parallel_for_; each image on its own, so the
// result does not depend on the number of threads). `progress` gets (done, total) after
// every frame, from worker threads but never two at once; total is the source's size_hint,
// else its estimated_frames, and at least done.
DescribedFrames describe_frames(const Describer& describer, FrameSource& source,
                                const std::function<void(std::size_t, std::size_t)>& progress = {});

// Groups n consecutive rows into one: rows [0, n), [n, 2n), ...; a shorter last group
// is kept. Codes: per-bit majority, a tie (even group) decided by the group's first
// frame. Floats: the mean, scaled to unit L2 norm when `renormalise` (a zero mean stays
// zero).
DescriptorMatrix group_frames(const DescriptorMatrix& rows, std::size_t n, bool renormalise = true);

// Concatenates per-channel descriptors of one image: codes bit after bit, floats value
// after value. All parts must be of one kind and have the same row count.
DescriptorMatrix stack_descriptors(const std::vector<const DescriptorMatrix*>& parts);

}  // namespace seqloc
