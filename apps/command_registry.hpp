#pragma once
// Each subcommand of `seqloc` lives in its own cmd_*.cpp and registers itself here, so
// adding a command never touches the others. A command's callback may throw
// seqloc::Error; main() turns it into "seqloc <command>: error: ..." and exit code 1.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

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

}  // namespace seqloc::app
