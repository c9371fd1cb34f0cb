#pragma once
// `seqloc map publish` and `seqloc map add --redis`: a map's LSH tables uploaded to a Redis
// Cluster (hashing/redis/publish.hpp). Shared by cmd_map.cpp (map add) and
// cmd_map_publish.cpp.
#include <string>

#include <CLI/CLI.hpp>

#include "maps/map.hpp"

namespace seqloc::app {

struct PublishArgs {
  std::string redis;  // HOST:PORT[,HOST:PORT...]
  std::string index = "lsh:tables=6,key=12,seed=1";
  std::string prefix = "seqloc";
  std::size_t batch = 200'000;
  bool replace = false;
};

// --redis (required when `required`), --index, --prefix, --batch, --replace.
void add_publish_options(CLI::App* cmd, PublishArgs& a, bool required);
// Publishes what the cluster does not hold yet and prints what it did and the
// candidate_index string for the config. Throws seqloc::Error (no Redis support in this
// build, unreachable cluster, another map).
void publish_map(const Map& map, const std::string& map_path, const PublishArgs& a);

}  // namespace seqloc::app
