// `seqloc map publish MAP --redis HOST:PORT[,...]`: uploads the map's LSH tables to a
// Redis Cluster for the redis: candidate index (hashing/redis/). Batched and resumable;
// run again after `map add` (or use `map add --redis`), it sends only the new sequences.
#include <cstdio>

#include "apps/command_registry.hpp"
#include "apps/map_publish.hpp"
#include "apps/progress.hpp"
#include "hashing/index_spec.hpp"
#include "io/error.hpp"
#include "maps/map_io.hpp"
#ifdef SEQLOC_HAVE_REDIS
#include "hashing/redis/cluster.hpp"
#include "hashing/redis/publish.hpp"
#endif

namespace seqloc::app {

void add_publish_options(CLI::App* cmd, PublishArgs& a, bool required) {
  auto* r = cmd->add_option("--redis", a.redis,
                            "Redis Cluster nodes HOST:PORT[,HOST:PORT...] (any nodes of it)");
  if (required) r->required();
  cmd->add_option("--index", a.index,
                  "The tables' parameters: an lsh: or redis: index string (tables, key, seed; "
                  "default lsh:tables=6,key=12,seed=1)");
  cmd->add_option("--prefix", a.prefix, "Key prefix in the cluster (default seqloc)");
  cmd->add_option("--batch", a.batch, "Records per batch (default 200000)");
  cmd->add_flag("--replace", a.replace,
                "Empty the cluster first (FLUSHALL ASYNC on every master): it held another map");
}

#ifdef SEQLOC_HAVE_REDIS
void publish_map(const Map& map, const std::string& map_path, const PublishArgs& a) {
  const IndexSpec spec = parse_index_spec(a.index);
  if (spec.name != "lsh" && spec.name != "redis")
    throw make_error("--index " + a.index, "an lsh: or redis: index string");
  PublishOptions o;
  o.nodes = redis::parse_node_list(a.redis, "--redis");
  o.prefix = spec.text_of("prefix", a.prefix);
  o.lsh.tables = static_cast<std::uint32_t>(spec.get("tables", o.lsh.tables, 1, 64));
  o.lsh.key = static_cast<std::uint32_t>(spec.get("key", o.lsh.key, 1, 24));
  o.lsh.seed = spec.get("seed", o.lsh.seed, 0, ~std::uint64_t{0});
  const auto name = map.metadata().find("name");
  o.map_name = name == map.metadata().end() ? map_path : name->second;
  o.batch_records = a.batch;
  o.replace = a.replace;
  std::vector<const DescriptorMatrix*> seqs;
  for (const auto& s : map.sequences()) seqs.push_back(&s.descriptors());
  Progress progress("publishing batches");
  std::size_t current = ~std::size_t{0};
  o.progress = [&](const PublishProgress& p) {
    if (p.sequence != current) progress.finish(), current = p.sequence;
    progress.update(p.batch, p.batches);
  };
  const PublishReport r = publish_index(seqs, o);
  progress.finish();
  std::printf("published %s to %s (prefix '%s'): ", map_path.c_str(), a.redis.c_str(),
              o.prefix.c_str());
  if (r.sequences_published == 0)
    std::printf("the cluster already held all %zu sequences\n", seqs.size());
  else
    std::printf("sequences %zu-%zu%s, %zu records, %.1f MB in %.1f s (%.0f records/s, %.1f MB/s)\n",
                r.sequences_before, r.sequences_before + r.sequences_published - 1,
                r.resumed ? " (an interrupted upload finished)" : "", r.records, r.bytes / 1e6,
                r.seconds, static_cast<double>(r.records) / r.seconds, r.bytes / 1e6 / r.seconds);
  std::printf("replicas in sync: %zu of %zu masters\n", r.replicas_acked, r.masters);
  std::string nodes = a.redis;
  for (char& c : nodes)
    if (c == ',') c = '+';
  std::printf("candidate_index: redis:nodes=%s,prefix=%s,tables=%u,key=%u,seed=%llu\n",
              nodes.c_str(), o.prefix.c_str(), o.lsh.tables, o.lsh.key,
              static_cast<unsigned long long>(o.lsh.seed));
}
#else
void publish_map(const Map&, const std::string&, const PublishArgs&) {
  throw Error("map publish: this build has no Redis support (libhiredis-dev was not found)");
}
#endif

namespace {

struct PublishCommandArgs {
  std::string map;
  PublishArgs publish;
  bool no_verify = false;
};

const RegisterCommand publish_command("map-publish", 23, [](CLI::App& app) {
  CLI::App* map = app.get_subcommand("map");  // registered by cmd_map.cpp (order 21)
  auto a = std::make_shared<PublishCommandArgs>();
  auto* cmd = map->add_subcommand(
      "publish", "Upload the map's LSH tables to a Redis Cluster (for the redis: index)");
  cmd->add_option("MAP", a->map, "Map directory")->required();
  add_publish_options(cmd, a->publish, true);
  cmd->add_flag("--no-verify", a->no_verify, "Skip the checksums when loading");
  cmd->footer(
      "Example:\n  scripts/redis-cluster.sh start /tmp/cluster   # prints the nodes\n"
      "  seqloc map publish maps/town --redis 127.0.0.1:7000 --index lsh:tables=8,key=20\n"
      "Interrupted, the same command again finishes the upload; after map add it sends the "
      "new sequences only.");
  cmd->callback([a] {
    LoadMapOptions lo;
    lo.verify_checksums = !a->no_verify;
    const Map m = load_map(a->map, lo);
    publish_map(m, a->map, a->publish);
  });
});

}  // namespace
}  // namespace seqloc::app
