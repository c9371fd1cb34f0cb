// `seqloc map link MAP`: correspondences from appearance (the graph search between every
// two sequences), for drives recorded without positions. Saved atomically into the map.
#include <cstdio>

#include "apps/command_registry.hpp"
#include "apps/map_lock_cli.hpp"
#include "apps/progress.hpp"
#include "io/error.hpp"
#include "mapping/link.hpp"
#include "maps/map_io.hpp"

namespace seqloc::app {
namespace {

struct LinkArgs {
  std::string map, config;
  bool dry_run = false;
  bool no_wait = false;
};

void run_link(const LinkArgs& a) {
  const LocalizerConfig cfg = load_localizer_config(a.config);
  MapWriteLock lock;
  if (!a.dry_run) lock = lock_map(a.map, a.no_wait);  // held from the load to the save
  Map map = load_map(a.map);
  const std::size_t before = map.correspondence_count();
  Progress progress("sequence pairs linked");
  LinkReport report;
  const auto pairs = link_by_appearance(
      map, cfg, &report, [&](std::size_t d, std::size_t n) { progress.update(d, n); });
  progress.finish();
  map.add_correspondences(pairs);
  std::printf(
      "matched %zu of %zu frames over %zu pairs of sequences: %zu correspondences "
      "(%zu new)\n",
      report.matched, report.queries, report.pairs_of_sequences, pairs.size(),
      map.correspondence_count() - before);
  if (a.dry_run) {
    std::printf("dry run: %s not changed\n", a.map.c_str());
    return;
  }
  SaveMapOptions opt;
  opt.replace = true;
  opt.lock = &lock;
  save_map(map, a.map, opt);
  std::printf("saved %s\n", a.map.c_str());
}

const RegisterCommand link_command("map-link", 22, [](CLI::App& app) {
  CLI::App* map = app.get_subcommand("map");  // registered by cmd_map.cpp (order 21)
  auto a = std::make_shared<LinkArgs>();
  auto* cmd = map->add_subcommand(
      "link", "Correspondences from appearance between the map's sequences (graph search)");
  cmd->add_option("MAP", a->map, "Map directory")->required();
  cmd->add_option("--config", a->config, "YAML config (the localizer section is used)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--dry-run", a->dry_run, "Report what would be linked, change nothing");
  cmd->add_flag("--no-wait", a->no_wait,
                "Fail at once when another process is writing the map (default: wait)");
  cmd->callback([a] { run_link(*a); });
});

}  // namespace
}  // namespace seqloc::app
