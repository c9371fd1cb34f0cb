#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include "apps/command_registry.hpp"
#include "io/error.hpp"
#include "seqloc/version.hpp"

namespace seqloc::app {
std::vector<CommandSpec>& command_registry() {
  static std::vector<CommandSpec> commands;
  return commands;
}
}  // namespace seqloc::app

int main(int argc, char** argv) {
  CLI::App app{"seqloc: life-long visual place recognition on multi-sequence maps"};
  app.set_version_flag("--version", std::string("seqloc ") + SEQLOC_VERSION_STRING);
  app.require_subcommand(1);
  return seqloc::app::run_commands(app, [&] { app.parse(argc, argv); });
}
