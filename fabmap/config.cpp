#include "fabmap/config.hpp"

#include "features/descriptor_config.hpp"
#include "io/error.hpp"
#include "io/yaml_fields.hpp"

namespace seqloc::fabmap {

using yaml::check_keys;
using yaml::require;
using yaml::scalar;

void FabMapConfig::validate(const std::string& where) const {
  LocalFeatureConfig f = features;
  if (channels.empty()) throw make_error(where + ".channels", "needs at least one channel");
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const std::string w = where + ".channels[" + std::to_string(i) + "]";
    f.threshold = channels[i].threshold;
    f.validate(w);
    if (channels[i].words < 2) throw make_error(w + ".words", "must be at least 2");
    if (channels[i].words > 1'000'000) throw make_error(w + ".words", "must be at most 1000000");
    for (std::size_t j = 0; j < i; ++j)
      if (channels[j].channel == channels[i].channel)
        throw make_error(w + ".channel", "channel " + channels[i].channel.name() + " listed twice");
  }
  VocabularyTrainConfig v = vocabulary;
  v.words = channels.front().words;
  v.validate(features.type, where + ".vocabulary");
  detector.validate(where + ".detector");
  if (!(new_place_prior >= 0 && new_place_prior < 1))
    throw make_error(where + ".new_place.prior", "must be in [0, 1)");
  if (tree.candidates < 1) throw make_error(where + ".tree.candidates", "must be at least 1");
  if (tree.candidates > 100'000)
    throw make_error(where + ".tree.candidates", "must be at most 100000");
  if (new_place_samples > 10'000'000)
    throw make_error(where + ".new_place.samples", "must be at most 10000000");
  if (grouping.size > 10'000) throw make_error(where + ".grouping.size", "must be at most 10000");
  if (motion_window > 1'000'000) throw make_error(where + ".motion.window", "must be at most 1000000");
  if (!(tree.smoothing > 0)) throw make_error(where + ".tree.smoothing", "must be positive");
  if (grouping.size < 1) throw make_error(where + ".grouping.size", "must be at least 1");
  if (grouping.min_count < 1) throw make_error(where + ".grouping.min_count", "must be at least 1");
  if (!(motion_uniform > 0 && motion_uniform <= 1))
    throw make_error(where + ".motion.uniform", "must be in (0, 1]");
}

namespace {

YAML::Node section(const YAML::Node& node, const std::string& key, const std::string& where,
                   const std::vector<std::string>& keys) {
  const YAML::Node s = require(node, key, where);
  check_keys(s, where + "." + key, keys);
  return s;
}

}  // namespace

FabMapConfig parse_fabmap_config(const YAML::Node& node, const std::string& where) {
  check_keys(node, where,
             {"features", "channels", "vocabulary", "tree", "detector", "new_place", "grouping",
              "motion"});
  FabMapConfig c;
  {
    const std::string w = where + ".features";
    const YAML::Node f = section(node, "features", where, {"type", "upscale", "max_features"});
    c.features.type = parse_local_feature_type(
        scalar<std::string>(f, "type", w, "kaze, akaze or orb"), w + ".type");
    c.features.upscale = scalar<double>(f, "upscale", w, "a number");
    c.features.max_features = scalar<int>(f, "max_features", w, "a whole number");
  }
  {
    const std::string w = where + ".channels";
    const YAML::Node list = require(node, "channels", where);
    if (!list.IsSequence() || list.size() == 0)
      throw make_error(w, "expected a non-empty list of {channel, threshold, words}");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string wi = w + "[" + std::to_string(i) + "]";
      const YAML::Node ch = list[i];
      check_keys(ch, wi, {"channel", "threshold", "words"});
      ChannelConfig cc;
      try {
        cc.channel = parse_channel(scalar<std::string>(ch, "channel", wi, "a channel name"));
      } catch (const Error& e) {
        throw make_error(wi + ".channel", e.what());
      }
      cc.threshold = scalar<double>(ch, "threshold", wi, "a number");
      const long words = scalar<long>(ch, "words", wi, "a whole number");
      if (words < 2) throw make_error(wi + ".words", "must be at least 2");
      cc.words = static_cast<std::size_t>(words);
      c.channels.push_back(cc);
    }
  }
  {
    const std::string w = where + ".vocabulary";
    const YAML::Node v =
        section(node, "vocabulary", where, {"lookup", "iterations", "max_descriptors", "seed"});
    c.vocabulary.lookup =
        parse_word_lookup(scalar<std::string>(v, "lookup", w, "exact or kdtree"), w + ".lookup");
    c.vocabulary.iterations = scalar<int>(v, "iterations", w, "a whole number");
    const long md = scalar<long>(v, "max_descriptors", w, "a whole number");
    if (md < 0) throw make_error(w + ".max_descriptors", "must be >= 0");
    c.vocabulary.max_descriptors = static_cast<std::size_t>(md);
    c.vocabulary.seed = scalar<std::uint64_t>(v, "seed", w, "a whole number");
  }
  {
    const std::string w = where + ".tree";
    const YAML::Node t = section(node, "tree", where, {"candidates", "smoothing"});
    const long k = scalar<long>(t, "candidates", w, "a whole number");
    if (k < 1) throw make_error(w + ".candidates", "must be at least 1");
    c.tree.candidates = static_cast<std::size_t>(k);
    c.tree.smoothing = scalar<double>(t, "smoothing", w, "a number");
  }
  {
    const std::string w = where + ".detector";
    const YAML::Node d = section(node, "detector", where, {"p_z_given_e", "p_z_given_not_e"});
    c.detector.p_z_given_e = scalar<double>(d, "p_z_given_e", w, "a probability");
    c.detector.p_z_given_not_e = scalar<double>(d, "p_z_given_not_e", w, "a probability");
  }
  {
    const std::string w = where + ".new_place";
    const YAML::Node n = section(node, "new_place", where, {"samples", "seed", "prior"});
    const long s = scalar<long>(n, "samples", w, "a whole number");
    if (s < 0) throw make_error(w + ".samples", "must be >= 0");
    c.new_place_samples = static_cast<std::size_t>(s);
    c.new_place_seed = scalar<std::uint64_t>(n, "seed", w, "a whole number");
    c.new_place_prior = scalar<double>(n, "prior", w, "a probability");
  }
  {
    const std::string w = where + ".grouping";
    const YAML::Node g = section(node, "grouping", where, {"size", "min_count"});
    const long size = scalar<long>(g, "size", w, "a whole number");
    const long mc = scalar<long>(g, "min_count", w, "a whole number");
    if (size < 1) throw make_error(w + ".size", "must be at least 1");
    if (mc < 1) throw make_error(w + ".min_count", "must be at least 1");
    c.grouping.size = static_cast<std::size_t>(size);
    c.grouping.min_count = static_cast<std::uint32_t>(mc);
  }
  {
    const std::string w = where + ".motion";
    const YAML::Node m = section(node, "motion", where, {"enabled", "window", "uniform"});
    c.motion = scalar<bool>(m, "enabled", w, "true or false");
    const long win = scalar<long>(m, "window", w, "a whole number");
    if (win < 0) throw make_error(w + ".window", "must be >= 0");
    c.motion_window = static_cast<std::size_t>(win);
    c.motion_uniform = scalar<double>(m, "uniform", w, "a number in (0, 1]");
  }
  c.validate(where);
  return c;
}

FabMapConfig load_fabmap_config(const std::string& path) {
  return fabmap_config_from_root(load_yaml_file(path, "config file"), path);
}

FabMapConfig fabmap_config_from_root(const YAML::Node& root, const std::string& path) {
  if (!root.IsMap()) throw make_error(path, "expected a mapping at the top level");
  if (!root["fabmap"]) throw make_error(path, "missing section 'fabmap'");
  return parse_fabmap_config(root["fabmap"], path + ": fabmap");
}

}  // namespace seqloc::fabmap
