// seqloc-bench: the benchmark suites as their own program (`seqloc bench ARGS` runs
// `seqloc-bench ARGS`). The suites register under the `bench` command as they did inside
// seqloc (cmd_bench.cpp, order 90; bench map at 91), so arguments, help and messages
// ("seqloc bench: error: ...") are the same whichever program is called.
#include <algorithm>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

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
  CLI::App app{"seqloc bench: the benchmark suites of seqloc"};
  app.name("seqloc");
  app.set_version_flag("--version", std::string("seqloc ") + SEQLOC_VERSION_STRING);
  app.require_subcommand(1);
  // `seqloc-bench scaling ...` is `seqloc bench scaling ...`; CLI11 takes arguments reversed.
  std::vector<std::string> args;
  for (int i = argc - 1; i >= 1; --i) args.emplace_back(argv[i]);
  args.emplace_back("bench");
  return seqloc::app::run_commands(app, [&] { app.parse(args); });
}
