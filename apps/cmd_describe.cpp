// `seqloc describe`: images of one drive -> descriptors (.npy) and a summary.
// `seqloc learn-bits`: learn an LDB bit selection from a user's own images.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>

#include "apps/command_registry.hpp"
#include "apps/progress.hpp"
#include "features/describer.hpp"
#include "features/descriptor_config.hpp"
#include "features/distance.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"

#include <nlohmann/json.hpp>

namespace seqloc::app {
namespace {

struct DescribeArgs {
  std::string config;
  std::string images;
  std::string out;
  std::string json;
  bool skip_unreadable = false;
};

// Distance between two rows of one matrix, whatever its kind (Hamming or cosine).
double row_distance(const DescriptorMatrix& m, std::size_t a, std::size_t b) {
  if (m.is_binary()) return hamming_distance(m.code(a), m.code(b), m.words_per_row());
  return float_distance(m.vec(a), m.vec(b), m.dims(), FloatMetric::Cosine);
}

void run_describe(const DescribeArgs& args) {
  const DescriptorConfig cfg = load_descriptor_config(args.config);
  const Describer describer(cfg);
  const std::vector<std::string> paths = resolve_images(args.images);
  const DescriptorSpec spec = describer.spec();
  std::printf("describing %zu images from %s\n", paths.size(), args.images.c_str());
  std::printf("descriptor: %s\n", spec.summary().c_str());
  Progress progress("described");
  DescribeOptions opt;
  opt.skip_unreadable = args.skip_unreadable;
  opt.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total); };
  const auto t0 = std::chrono::steady_clock::now();
  DescribedImages got = describe_images(describer, paths, opt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish();
  const DescriptorMatrix out = describer.group(got.descriptors);
  for (const auto& bad : got.skipped)
    std::printf("skipped %s: %s\n", bad.path.c_str(), bad.problem.c_str());
  std::printf("described %zu images in %.2f s (%.0f images/s on all cores)\n",
              got.descriptors.rows(), secs, static_cast<double>(got.descriptors.rows()) / secs);
  if (cfg.group > 1)
    std::printf("grouped %d frames per descriptor: %zu descriptors\n", cfg.group, out.rows());

  // What the descriptors look like: are neighbouring frames closer than random pairs?
  double consecutive = 0, random_pairs = 0, density = 0;
  std::size_t nc = 0, nr = 0;
  std::mt19937_64 rng(1);
  for (std::size_t i = 0; i + 1 < out.rows(); ++i, ++nc) consecutive += row_distance(out, i, i + 1);
  for (std::size_t k = 0; k < 2000 && out.rows() > 1; ++k, ++nr)
    random_pairs += row_distance(out, rng() % out.rows(), rng() % out.rows());
  if (out.is_binary()) {
    for (std::size_t i = 0; i < out.rows(); ++i)
      for (std::size_t w = 0; w < out.words_per_row(); ++w)
        density += static_cast<double>(__builtin_popcountll(out.code(i)[w]));
    density /= static_cast<double>(out.rows() * out.dims());
    std::printf("bits set: %.1f%%\n", 100.0 * density);
  }
  const char* unit = out.is_binary() ? "bits (Hamming)" : "(cosine distance)";
  if (nc) std::printf("mean distance, consecutive frames: %.3f %s\n", consecutive / nc, unit);
  if (nr) std::printf("mean distance, random pairs:       %.3f %s\n", random_pairs / nr, unit);
  if (!args.out.empty()) {
    write_npy(args.out, out);
    std::printf("wrote %s: %zu x %zu %s\n", args.out.c_str(), out.rows(),
                out.is_binary() ? out.row_bytes() : out.dims(),
                out.is_binary() ? "uint8 (packed bits, LSB first)" : "float32");
  }
  if (!args.json.empty()) {
    nlohmann::ordered_json j;
    j["images"] = paths.size();
    j["described"] = got.descriptors.rows();
    j["descriptors"] = out.rows();
    j["seconds"] = secs;
    nlohmann::ordered_json fields = nlohmann::ordered_json::object();
    for (const auto& [key, value] : spec.fields()) fields[key] = value;  // strings, as before
    j["spec"] = std::move(fields);
    nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
    for (const auto& s : got.skipped) skipped.push_back(s.path);
    j["skipped"] = std::move(skipped);
    j["mean_distance_consecutive"] = nc ? consecutive / nc : 0.0;
    j["mean_distance_random"] = nr ? random_pairs / nr : 0.0;
    write_file_atomically(args.json, j.dump(2) + "\n");
  }
}

struct LearnArgs {
  std::string images;
  std::string out;
  std::size_t count = 256;
  double max_correlation = 0.2;
};

void run_learn_bits(const LearnArgs& args) {
  const std::vector<std::string> paths = resolve_images(args.images);
  DescriptorConfig cfg;
  cfg.ldb_selection = full_ldb_selection();
  const Describer full(cfg);
  Progress progress("described");
  DescribeOptions opt;
  opt.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total); };
  const DescribedImages got = describe_images(full, paths, opt);
  progress.finish();
  const LdbSelection sel = learn_ldb_selection(got.descriptors, args.count, args.max_correlation);
  write_ldb_selection(args.out, sel);
  std::printf("learned %zu of 1386 LDB bits from %zu images: %s\nwrote %s\n", sel.size(),
              got.descriptors.rows(), sel.name.c_str(), args.out.c_str());
  std::printf("use it with `ldb_bits: %s` in the descriptor section of a config\n",
              args.out.c_str());
}

const RegisterCommand describe_command("describe", 10, [](CLI::App& app) {
  auto args = std::make_shared<DescribeArgs>();
  auto* cmd = app.add_subcommand("describe", "Describe the images of one drive");
  cmd->add_option("--config", args->config, "YAML config with a descriptor section")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--images", args->images, "Image folder (natural order) or a list file")
      ->required();
  cmd->add_option("--out", args->out, "Write the descriptors to this .npy file");
  cmd->add_option("--json", args->json, "Write a JSON summary to this file");
  cmd->add_flag("--skip-unreadable", args->skip_unreadable,
                "Skip unreadable images (listed) instead of stopping");
  cmd->callback([args] { run_describe(*args); });
});

const RegisterCommand learn_command("learn-bits", 11, [](CLI::App& app) {
  auto args = std::make_shared<LearnArgs>();
  auto* cmd = app.add_subcommand(
      "learn-bits", "Learn an LDB bit selection (balanced, least correlated bits) from images");
  cmd->add_option("--images", args->images, "Image folder or list file")->required();
  cmd->add_option("--out", args->out, "Selection file to write (YAML)")->required();
  cmd->add_option("--count", args->count, "Bits to select")->check(CLI::Range(1, 1386));
  cmd->add_option("--max-correlation", args->max_correlation, "Starting correlation threshold")
      ->check(CLI::Range(0.0, 1.0));
  cmd->callback([args] { run_learn_bits(*args); });
});

}  // namespace
}  // namespace seqloc::app
