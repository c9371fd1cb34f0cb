#include "eval/eval_fabmap.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include <opencv2/core/utility.hpp>

#include "fabmap/fabmap.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

using Clock = std::chrono::steady_clock;

struct Place {
  FrameRef first;
  std::uint32_t count;
};

// The map's places (groups of `size` frames within each sequence) and their bags.
struct Places {
  std::vector<Place> places;
  std::vector<fabmap::Bag> bags;
};

Places make_places(const Map& map, const std::vector<fabmap::WordCounts>& words,
                   const fabmap::Grouping& g) {
  if (words.size() != map.frame_count())
    throw make_error("fabmap", std::to_string(words.size()) + " word sets for a map of " +
                                   std::to_string(map.frame_count()) + " frames");
  Places out;
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const std::size_t n = map.sequence(t).size();
    const std::size_t base = map.first_id(t);
    for (std::size_t j = 0; j < n; j += g.size) {
      const std::size_t count = std::min(g.size, n - j);
      out.places.push_back({{static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(j)},
                            static_cast<std::uint32_t>(count)});
      out.bags.push_back(fabmap::bag_of(fabmap::sum_counts(words, base + j, count), g.min_count));
    }
  }
  return out;
}

FrameRef frame_at(const Place& p, std::size_t offset) {
  return {p.first.sequence,
          p.first.frame + static_cast<std::uint32_t>(std::min<std::size_t>(offset, p.count - 1))};
}

// One posterior per query block, with the blocks' bags.
template <typename F>
void for_blocks(const Map& map, const std::vector<fabmap::WordCounts>& map_words,
                const std::vector<fabmap::WordCounts>& query_words,
                const fabmap::FabMapModel& model, const fabmap::FabMapConfig& cfg,
                FabMapRunStats* stats, F&& f) {
  cfg.validate("fabmap");
  const Places places = make_places(map, map_words, cfg.grouping);
  fabmap::FabMap fm(model, cfg);
  for (const auto& b : places.bags) fm.add_place(b);
  const std::vector<fabmap::Bag> blocks = fabmap::group_bags(query_words, cfg.grouping);
  double query_words_total = 0, postings = 0;
  std::vector<double> previous, prior;  // the motion model's state
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const auto t0 = Clock::now();
    const bool moved = cfg.motion && b > 0;
    if (moved) prior = fabmap::motion_prior(previous, cfg.motion_window, cfg.motion_uniform);
    const fabmap::Posterior post = fm.query(blocks[b], moved ? &prior : nullptr);
    if (cfg.motion) {
      previous.resize(post.log_p_place.size());
      for (std::size_t i = 0; i < previous.size(); ++i) previous[i] = std::exp(post.log_p_place[i]);
    }
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    f(b, places.places, post, secs);
    query_words_total += static_cast<double>(blocks[b].size());
    if (stats) postings += static_cast<double>(fm.postings_visited(blocks[b]));
  }
  if (stats) {
    stats->places = places.places.size();
    stats->mean_query_words =
        blocks.empty() ? 0 : query_words_total / static_cast<double>(blocks.size());
    double pw = 0;
    for (const auto& b : places.bags) pw += static_cast<double>(b.size());
    stats->mean_place_words =
        places.bags.empty() ? 0 : pw / static_cast<double>(places.bags.size());
    stats->postings_per_query = blocks.empty() ? 0 : postings / static_cast<double>(blocks.size());
  }
}

}  // namespace

std::vector<fabmap::WordCounts> fabmap_stream_words(const fabmap::FabMapModel& model,
                                                    FrameSource& frames, const std::string& where,
                                                    const fabmap::TrainProgress& progress,
                                                    std::vector<std::string>* names) {
  std::vector<fabmap::WordCounts> out;
  std::vector<std::string> bad;
  std::vector<cv::Mat> batch;
  std::vector<std::string> batch_names;
  // Batches of 64 frames: memory is one batch of images whatever the drive's length.
  auto flush = [&] {
    if (batch.empty()) return;
    const std::size_t first = out.size();
    out.resize(first + batch.size());
    std::vector<std::string> why(batch.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(batch.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto k = static_cast<std::size_t>(i);
        try {
          out[first + k] = model.describe(batch[k]);
        } catch (const cv::Exception& e) {
          why[k] = std::string("cannot describe: ") + e.err;
        } catch (const std::exception& e) {
          why[k] = e.what();
        }
      }
    });
    for (std::size_t k = 0; k < why.size(); ++k)
      if (!why[k].empty()) bad.push_back(batch_names[k] + ": " + why[k]);
    batch.clear();
    batch_names.clear();
    if (progress) progress("words", out.size(), std::max(out.size(), frames.size_hint()));
  };
  while (true) {
    QueryFrame f;
    try {
      if (!frames.next(f)) break;
    } catch (const FrameError& e) {
      bad.push_back(e.what());
      out.emplace_back();  // keeps the frames' positions; the run fails below
      continue;
    }
    if (f.image.empty())
      throw make_error(where, "FAB-MAP needs images, not descriptors (" + f.name + ")");
    if (names) names->push_back(f.name);
    batch.push_back(std::move(f.image));
    batch_names.push_back(std::move(f.name));
    if (batch.size() >= 64) flush();
  }
  flush();
  if (!bad.empty()) {
    std::string msg = std::to_string(bad.size()) + " frames could not be read or described:";
    for (std::size_t k = 0; k < bad.size() && k < 20; ++k) msg += "\n  " + bad[k];
    throw make_error(where, msg);
  }
  return out;
}

std::vector<fabmap::WordCounts> fabmap_map_words(const fabmap::FabMapModel& model, const Map& map,
                                                 const fabmap::TrainProgress& progress) {
  std::vector<fabmap::WordCounts> words;
  words.reserve(map.frame_count());
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const Sequence& s = map.sequence(t);
    const auto frames = open_sequence_frames(s);
    std::vector<fabmap::WordCounts> w =
        fabmap_stream_words(model, *frames, "map sequence " + s.name(), progress);
    if (w.size() != s.size())
      throw make_error(
          "map sequence " + s.name(),
          "read " + std::to_string(w.size()) + " frames of its " + std::to_string(s.size()));
    for (auto& x : w) words.push_back(std::move(x));
  }
  return words;
}

MethodRun run_fabmap_words(const Map& map, const std::vector<fabmap::WordCounts>& map_words,
                           const std::vector<fabmap::WordCounts>& query_words,
                           const fabmap::FabMapModel& model, const fabmap::FabMapConfig& cfg,
                           std::size_t k, FabMapRunStats* stats) {
  MethodRun run;
  run.name = "fabmap";
  const std::size_t nq = query_words.size();
  run.best.resize(nq);
  run.ranked.resize(nq);
  run.seconds.resize(nq);
  const std::size_t n = cfg.grouping.size;
  for_blocks(map, map_words, query_words, model, cfg, stats,
             [&](std::size_t b, const std::vector<Place>& places, const fabmap::Posterior& post,
                 double secs) {
               const std::size_t first = b * n, last = std::min(nq, first + n);
               std::vector<std::uint32_t> order(places.size());
               std::iota(order.begin(), order.end(), 0u);
               const std::size_t top = std::min(k > 0 ? k : 1, order.size());
               std::partial_sort(order.begin(), order.begin() + static_cast<long>(top), order.end(),
                                 [&](std::uint32_t x, std::uint32_t y) {
                                   const double a = post.log_p_place[x], c = post.log_p_place[y];
                                   return a != c ? a > c : x < y;
                                 });
               for (std::size_t q = first; q < last; ++q) {
                 run.seconds[q] = secs / static_cast<double>(last - first);
                 if (top == 0) continue;
                 const std::size_t offset = q - first;
                 run.best[q].present = true;
                 run.best[q].match = frame_at(places[order[0]], offset);
                 run.best[q].score = -post.log_p_place[order[0]];
                 for (std::size_t r = 0; r < std::min(k, top); ++r)
                   run.ranked[q].push_back(
                       {frame_at(places[order[r]], offset), -post.log_p_place[order[r]]});
               }
             });
  run.evaluations = 0;
  return run;
}

MethodRun run_fabmap(const Map& map, FrameSource& queries, const fabmap::FabMapModel& model,
                     const fabmap::FabMapConfig& cfg, std::size_t k, FabMapRunStats* stats) {
  model.check_config(cfg, "fabmap");
  const auto t0 = Clock::now();
  const auto map_words = fabmap_map_words(model, map);
  const auto query_words = fabmap_stream_words(model, queries, "the query drive");
  const double describe = std::chrono::duration<double>(Clock::now() - t0).count();
  MethodRun run = run_fabmap_words(map, map_words, query_words, model, cfg, k, stats);
  if (stats && !map_words.empty())
    stats->describe_seconds_per_image =
        describe / static_cast<double>(map_words.size() + query_words.size());
  return run;
}

std::vector<float> fabmap_cost_matrix(const Map& map,
                                      const std::vector<fabmap::WordCounts>& map_words,
                                      const std::vector<fabmap::WordCounts>& query_words,
                                      const fabmap::FabMapModel& model,
                                      const fabmap::FabMapConfig& cfg) {
  const std::size_t cols = map.frame_count(), nq = query_words.size(), n = cfg.grouping.size;
  std::vector<float> out(nq * cols, 0.0f);
  for_blocks(
      map, map_words, query_words, model, cfg, nullptr,
      [&](std::size_t b, const std::vector<Place>& places, const fabmap::Posterior& post, double) {
        std::vector<float> row(cols);
        for (std::size_t p = 0; p < places.size(); ++p) {
          const std::size_t id = map.id(places[p].first);
          for (std::size_t i = 0; i < places[p].count; ++i)
            row[id + i] = static_cast<float>(-post.log_p_place[p]);
        }
        for (std::size_t q = b * n; q < std::min(nq, b * n + n); ++q)
          std::copy(row.begin(), row.end(), out.begin() + static_cast<long>(q * cols));
      });
  return out;
}

MatrixCosts fabmap_matrix_costs(const Map& map, const std::vector<fabmap::WordCounts>& map_words,
                                const std::vector<fabmap::WordCounts>& query_words,
                                const fabmap::FabMapModel& model, const fabmap::FabMapConfig& cfg) {
  return MatrixCosts(query_words.size(), map.frame_count(),
                     fabmap_cost_matrix(map, map_words, query_words, model, cfg),
                     MatrixCosts::Values::Cost);
}

}  // namespace seqloc
