#include "fabmap/model.hpp"

#include <algorithm>
#include <numeric>
#include <random>

#include <opencv2/core/persistence.hpp>

#include "io/error.hpp"
#include "io/file_input.hpp"
#include "io/image_file.hpp"
#include "io/parallel.hpp"

namespace seqloc::fabmap {

namespace {

constexpr const char* kFormat = "seqloc-fabmap-model";
constexpr int kVersion = 1;

// fn(i) for i in [0, n) on up to `threads` threads (0 = all), through the libraries' one
// parallel loop; progress from the calling thread every 32 tasks; the error of the lowest
// failing index is rethrown as a seqloc::Error (deterministic whatever the scheduling).
void parallel_indices(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& fn,
                      const std::string& stage, const TrainProgress& progress) {
  ParallelOptions o;
  o.threads = threads;
  if (progress) {
    o.chunk = 32;
    o.progress = [&](std::size_t done, std::size_t total) { progress(stage, done, total); };
  }
  try {
    parallel_for_index(n, fn, o);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(e.what());
  }
}

cv::Mat read_image(const std::string& path) {
  return read_image_file(path);
}

cv::Mat channel_image(const cv::Mat& image, const ChannelSpec& spec) {
  return make_channel(image, spec);
}

std::vector<std::size_t> seeded_choice(std::size_t total, std::size_t n, std::uint64_t seed) {
  std::vector<std::size_t> idx(total);
  std::iota(idx.begin(), idx.end(), 0);
  if (n == 0 || n >= total) return idx;
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n; ++i)
    std::swap(idx[i], idx[i + static_cast<std::size_t>(rng() % (total - i))]);
  idx.resize(n);
  std::sort(idx.begin(), idx.end());
  return idx;
}

// Trains from per-image, per-channel descriptors.
FabMapModel train_from_descriptors(const std::vector<std::vector<cv::Mat>>& desc,
                                   const FabMapConfig& config, const TrainProgress& progress) {
  config.validate("fabmap");
  if (desc.empty()) throw make_error("fabmap train", "no training images");
  FabMapModel model;
  model.features = config.features;
  model.training_images = desc.size();
  std::uint32_t offset = 0;
  for (std::size_t c = 0; c < config.channels.size(); ++c) {
    const ChannelConfig& cc = config.channels[c];
    const std::string name = "fabmap channel " + cc.channel.name();
    if (progress) progress("vocabulary " + cc.channel.name(), c, config.channels.size());
    cv::Mat all;
    for (const auto& d : desc)
      if (!d[c].empty()) all.push_back(d[c]);
    if (all.empty())
      throw make_error(name,
                       "no keypoints in any training image: lower its threshold or raise upscale");
    model.training_words_per_image.push_back(static_cast<double>(all.rows) /
                                             static_cast<double>(desc.size()));
    VocabularyTrainConfig vc = config.vocabulary;
    vc.words = cc.words;
    ChannelModel cm;
    cm.channel = cc.channel;
    cm.threshold = cc.threshold;
    try {
      cm.vocabulary = Vocabulary::train(all, config.features.type, vc);
    } catch (const Error& e) {
      throw make_error(name, e.what());
    }
    cm.offset = offset;
    offset += static_cast<std::uint32_t>(cm.vocabulary.size());
    model.channels.push_back(std::move(cm));
  }
  std::vector<Bag> bags(desc.size());
  for (std::size_t i = 0; i < desc.size(); ++i) {
    std::vector<std::uint32_t> words;
    for (std::size_t c = 0; c < model.channels.size(); ++c)
      for (std::uint32_t w : model.channels[c].vocabulary.words_of(desc[i][c]))
        words.push_back(w + model.channels[c].offset);
    bags[i] = bag_of(count_words(words), 1);
  }
  if (progress) progress("tree", 0, 1);
  model.tree = train_chow_liu(bags, offset, config.tree);
  if (progress) progress("tree", 1, 1);
  for (std::size_t i : seeded_choice(bags.size(), config.new_place_samples, config.new_place_seed))
    model.samples.push_back(bags[i]);
  return model;
}

// A model with the config's features and channels but no vocabularies yet: enough to
// compute the per-channel descriptors of the training images.
FabMapModel untrained_model(const FabMapConfig& config) {
  config.validate("fabmap");
  FabMapModel probe;
  probe.features = config.features;
  for (const auto& cc : config.channels) {
    ChannelModel cm;
    cm.channel = cc.channel;
    cm.threshold = cc.threshold;
    probe.channels.push_back(cm);
  }
  return probe;
}

}  // namespace

cv::Mat FabMapModel::channel_descriptors(const cv::Mat& image, std::size_t c) const {
  LocalFeatureConfig f = features;
  f.threshold = channels.at(c).threshold;
  return compute_local_descriptors(channel_image(image, channels[c].channel), f);
}

WordCounts FabMapModel::describe(const cv::Mat& image) const {
  std::vector<std::uint32_t> words;
  for (std::size_t c = 0; c < channels.size(); ++c)
    for (std::uint32_t w : channels[c].vocabulary.words_of(channel_descriptors(image, c)))
      words.push_back(w + channels[c].offset);
  return count_words(words);
}

void FabMapModel::check_config(const FabMapConfig& config, const std::string& where) const {
  if (features.type != config.features.type)
    throw make_error(where, "model of feature type '" + to_string(features.type) +
                                "', the config asks for '" + to_string(config.features.type) + "'");
  if (features.upscale != config.features.upscale ||
      features.max_features != config.features.max_features)
    throw make_error(
        where,
        "model trained with another features.upscale or features.max_features than the config's");
  if (channels.size() != config.channels.size())
    throw make_error(where, "model has " + std::to_string(channels.size()) +
                                " channels, the config " + std::to_string(config.channels.size()));
  for (std::size_t c = 0; c < channels.size(); ++c) {
    if (!(channels[c].channel == config.channels[c].channel) ||
        channels[c].threshold != config.channels[c].threshold ||
        channels[c].vocabulary.size() != config.channels[c].words)
      throw make_error(
          where, "channel " + std::to_string(c) + " of the model (" + channels[c].channel.name() +
                     ", threshold " + std::to_string(channels[c].threshold) + ", " +
                     std::to_string(channels[c].vocabulary.size()) +
                     " words) is not the config's (" + config.channels[c].channel.name() + ")");
  }
}

void FabMapModel::save(const std::string& path) const {
  save_fs_document(path, kFormat, kVersion, [&](cv::FileStorage& fs) {
    fs << "features"
       << "{"
       << "type" << to_string(features.type) << "upscale" << features.upscale << "max_features"
       << features.max_features << "}";
    fs << "channels"
       << "[";
    for (const ChannelModel& c : channels) {
      fs << "{"
         << "channel" << c.channel.name() << "threshold" << c.threshold << "offset"
         << static_cast<int>(c.offset) << "vocabulary";
      c.vocabulary.write(fs);
      fs << "}";
    }
    fs << "]";
    std::vector<int> parent(tree.parent.begin(), tree.parent.end());
    fs << "tree"
       << "{"
       << "parent" << parent << "p_z" << tree.p_z << "p_z_given_p" << tree.p_z_given_p
       << "p_z_given_np" << tree.p_z_given_np << "training_bags"
       << static_cast<int>(tree.training_bags) << "}";
    std::vector<int> offsets{0}, words;
    for (const Bag& b : samples) {
      for (std::uint32_t w : b) words.push_back(static_cast<int>(w));
      offsets.push_back(static_cast<int>(words.size()));
    }
    fs << "samples"
       << "{"
       << "offsets" << offsets << "words" << words << "}";
    fs << "training_images" << static_cast<int>(training_images);
    fs << "training_words_per_image" << training_words_per_image;
  });
}

FabMapModel FabMapModel::load(const std::string& path, const FabMapConfig* expected) {
  cv::FileStorage fs = open_fs_document(path, kFormat, kVersion);
  FabMapModel m;
  try {
    const cv::FileNode f = fs["features"];
    if (!f.isMap()) throw make_error(path, "missing features");
    m.features.type =
        parse_local_feature_type(static_cast<std::string>(f["type"]), path + ": features.type");
    if (expected && m.features.type != expected->features.type)
      throw make_error(path, "model of feature type '" + to_string(m.features.type) +
                                 "', the config asks for '" + to_string(expected->features.type) +
                                 "'");
    m.features.upscale = static_cast<double>(f["upscale"]);
    m.features.max_features = static_cast<int>(f["max_features"]);
    const cv::FileNode chs = fs["channels"];
    if (!chs.isSeq() || chs.size() == 0) throw make_error(path, "missing channels");
    std::uint32_t offset = 0;
    for (std::size_t c = 0; c < chs.size(); ++c) {
      const cv::FileNode n = chs[static_cast<int>(c)];
      ChannelModel cm;
      cm.channel = parse_channel(static_cast<std::string>(n["channel"]));
      cm.threshold = static_cast<double>(n["threshold"]);
      cm.offset = static_cast<std::uint32_t>(static_cast<int>(n["offset"]));
      cm.vocabulary = Vocabulary::read(n["vocabulary"], path + ": channel " + cm.channel.name(),
                                       m.features.type);
      if (cm.offset != offset) throw make_error(path, "channel word offsets do not add up");
      offset += static_cast<std::uint32_t>(cm.vocabulary.size());
      m.channels.push_back(std::move(cm));
    }
    const cv::FileNode t = fs["tree"];
    if (!t.isMap()) throw make_error(path, "missing tree");
    std::vector<int> parent;
    t["parent"] >> parent;
    m.tree.parent.assign(parent.begin(), parent.end());
    t["p_z"] >> m.tree.p_z;
    t["p_z_given_p"] >> m.tree.p_z_given_p;
    t["p_z_given_np"] >> m.tree.p_z_given_np;
    m.tree.training_bags = static_cast<std::size_t>(static_cast<int>(t["training_bags"]));
    m.tree.validate(path);
    if (m.tree.words() != offset)
      throw make_error(path, "tree over " + std::to_string(m.tree.words()) +
                                 " words, vocabularies " + std::to_string(offset));
    std::vector<int> offsets, words;
    fs["samples"]["offsets"] >> offsets;
    fs["samples"]["words"] >> words;
    if (offsets.empty() || offsets.front() != 0 ||
        static_cast<std::size_t>(offsets.back()) != words.size())
      throw make_error(path, "corrupt new-place samples");
    for (std::size_t s = 0; s + 1 < offsets.size(); ++s) {
      if (offsets[s + 1] < offsets[s]) throw make_error(path, "corrupt new-place samples");
      Bag b;
      for (int k = offsets[s]; k < offsets[s + 1]; ++k) {
        if (words[static_cast<std::size_t>(k)] < 0 ||
            static_cast<std::uint32_t>(words[static_cast<std::size_t>(k)]) >= offset)
          throw make_error(path, "new-place sample word outside the vocabulary");
        b.push_back(static_cast<std::uint32_t>(words[static_cast<std::size_t>(k)]));
      }
      m.samples.push_back(std::move(b));
    }
    m.training_images = static_cast<std::size_t>(static_cast<int>(fs["training_images"]));
    fs["training_words_per_image"] >> m.training_words_per_image;
  } catch (const cv::Exception& e) {
    throw make_error(path, std::string("corrupt FAB-MAP model: ") + e.err);
  }
  if (expected) m.check_config(*expected, path);
  return m;
}

std::vector<WordCounts> describe_image_files(const FabMapModel& model,
                                             const std::vector<std::string>& images,
                                             const TrainProgress& progress, unsigned threads) {
  std::vector<WordCounts> out(images.size());
  parallel_indices(
      images.size(), threads,
      [&](std::size_t i) { out[i] = model.describe(read_image(images[i])); }, "words", progress);
  return out;
}

FabMapModel train_fabmap_model(const std::vector<std::string>& images, const FabMapConfig& config,
                               const TrainProgress& progress, unsigned threads) {
  const FabMapModel probe = untrained_model(config);
  std::vector<std::vector<cv::Mat>> desc(images.size());
  parallel_indices(
      images.size(), threads,
      [&](std::size_t i) {
        const cv::Mat image = read_image(images[i]);
        for (std::size_t c = 0; c < probe.channels.size(); ++c)
          desc[i].push_back(probe.channel_descriptors(image, c));
      },
      "describe", progress);
  return train_from_descriptors(desc, config, progress);
}

FabMapModel train_fabmap_model(const std::vector<cv::Mat>& images, const FabMapConfig& config,
                               const TrainProgress& progress) {
  const FabMapModel probe = untrained_model(config);
  std::vector<std::vector<cv::Mat>> desc(images.size());
  for (std::size_t i = 0; i < images.size(); ++i)
    for (std::size_t c = 0; c < probe.channels.size(); ++c)
      desc[i].push_back(probe.channel_descriptors(images[i], c));
  return train_from_descriptors(desc, config, progress);
}

}  // namespace seqloc::fabmap
