#pragma once
// A trained FAB-MAP model: per channel of the stack its image, detector threshold and
// vocabulary (words numbered across the stack: channel c's words start at its offset), the
// Chow-Liu tree over the stacked words, and the training bags sampled as new places.
//
// File (`seqloc fabmap train --out MODEL`): a YAML document (OpenCV FileStorage) with format
// `seqloc-fabmap-model`, format_version 1, the feature settings, the channels with their
// vocabularies, the tree, the new-place samples and an end marker, written atomically
// (temporary file, then rename). Loading names the file and the problem on a missing,
// truncated, corrupt or other-version file, and refuses a model whose feature type or
// channels are not the config's.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fabmap/bags.hpp"
#include "fabmap/chow_liu.hpp"
#include "fabmap/config.hpp"
#include "fabmap/vocabulary.hpp"

namespace seqloc::fabmap {

struct ChannelModel {
  ChannelSpec channel;
  double threshold = 0;
  Vocabulary vocabulary;
  std::uint32_t offset = 0;  // first stacked word of this channel
};

// Called with a stage name ("describe", "vocabulary", "words", "tree") and progress.
using TrainProgress =
    std::function<void(const std::string& stage, std::size_t done, std::size_t total)>;

class FabMapModel {
 public:
  LocalFeatureConfig features;  // type, upscale, max_features (threshold: per channel)
  std::vector<ChannelModel> channels;
  ChowLiuTree tree;
  std::vector<Bag> samples;  // new-place samples (training bags)
  std::size_t training_images = 0;
  std::vector<double> training_words_per_image;  // per channel, mean keypoints per image

  std::size_t words() const { return tree.words(); }
  // Local descriptors of one channel of an image (BGR or grey 8-bit).
  cv::Mat channel_descriptors(const cv::Mat& image, std::size_t channel) const;
  // The stacked word counts of an image.
  WordCounts describe(const cv::Mat& image) const;
  // Throws naming `where` when the config's feature type, upscale or channels differ.
  void check_config(const FabMapConfig& config, const std::string& where) const;

  void save(const std::string& path) const;
  // Checks the file, then (with `expected`) the config as check_config does.
  static FabMapModel load(const std::string& path, const FabMapConfig* expected = nullptr);
};

// Word counts of image files, on `threads` threads (0 = all cores); deterministic. Throws
// seqloc::Error naming the first file that cannot be read.
std::vector<WordCounts> describe_image_files(const FabMapModel& model,
                                             const std::vector<std::string>& images,
                                             const TrainProgress& progress = {},
                                             unsigned threads = 0);

// Trains vocabularies (one per channel), the Chow-Liu tree of the stacked training bags
// (every word seen, min count 1) and the new-place samples from the images.
FabMapModel train_fabmap_model(const std::vector<std::string>& images, const FabMapConfig& config,
                               const TrainProgress& progress = {}, unsigned threads = 0);

// The same from images already in memory (tests).
FabMapModel train_fabmap_model(const std::vector<cv::Mat>& images, const FabMapConfig& config,
                               const TrainProgress& progress = {});

}  // namespace seqloc::fabmap
