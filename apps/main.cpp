#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include "apps/command_registry.hpp"
#include "features/error.hpp"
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
  auto& commands = seqloc::app::command_registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.order < b.order; });
  for (auto& c : commands) c.add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const seqloc::Error& e) {
    std::string where;
    for (auto* sub : app.get_subcommands()) where += " " + sub->get_name();
    std::cerr << "seqloc" << where << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "seqloc: internal error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
