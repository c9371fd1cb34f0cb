#pragma once
// The node benchmark behind `seqloc bench ros`: a ROS master of its own on 127.0.0.1, the
// real seqloc_node, and this process publishing images at a camera's rate and timing each
// answer: message in (the image's stamp, set as it is published) to answer out (the Match
// heard here), against the Localizer's own time for that image (Match.localize_seconds),
// measured in the same run. Drops from the node's diagnostics.
#include <cstdint>
#include <string>
#include <vector>

namespace seqloc::ros1 {

struct NodeBenchOptions {
  std::string map;                  // map directory
  std::string config;               // localizer YAML ("" = built-in defaults)
  std::vector<std::string> images;  // query images, published in order (repeated if short)
  std::string node_binary;          // seqloc_node
  std::string work_dir;             // logs
  double rate_hz = 30;
  std::size_t frames = 900;
  int queue_size = 1;  // the node's ~queue_size (its default)
  double scale = 1;    // the images resized by this factor before publishing (camera sizes)
};

struct NodeBenchResult {
  std::size_t sent = 0, answered = 0, dropped = 0, dropped_before_queue = 0, failed = 0;
  double achieved_rate_hz = 0;
  // Per answered image, milliseconds.
  std::vector<double> latency_ms;   // image published -> Match heard
  std::vector<double> localize_ms;  // the Localizer's own time in the node
  std::vector<double> added_ms;     // latency - localize
  std::vector<std::uint64_t> query;  // the answer's query number (Match.query)
  std::string image_size;           // "64x32"
};

// Throws seqloc::Error when the master or the node cannot be started or never answer.
NodeBenchResult run_node_bench(const NodeBenchOptions& options);

}  // namespace seqloc::ros1
