#pragma once
// Each subcommand of `seqloc` lives in its own cmd_*.cpp and registers itself here, so
// adding a command never touches the others. A command's callback may throw
// seqloc::Error; main() turns it into "seqloc <command>: error: ..." and exit code 1.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <exception>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "io/error.hpp"

namespace seqloc::app {

struct CommandSpec {
  std::string name;
  int order;  // position in --help
  std::function<void(CLI::App& parent)> add;
};

std::vector<CommandSpec>& command_registry();

struct RegisterCommand {
  RegisterCommand(std::string name, int order, std::function<void(CLI::App&)> add) {
    command_registry().push_back({std::move(name), order, std::move(add)});
  }
};

// Adds the registered commands to `app` in their order, runs `parse()` and turns what it
// throws into the exit code: CLI11's own errors as CLI11 reports them, seqloc::Error as
// "seqloc <command>: error: ..." (1), anything else as an internal error (2). The main() of
// seqloc and of seqloc-bench.
template <class Parse>
int run_commands(CLI::App& app, Parse&& parse) {
  auto& commands = command_registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.order < b.order; });
  for (auto& c : commands) c.add(app);
  try {
    parse();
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

}  // namespace seqloc::app
