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
#include "features/error.hpp"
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
  auto& commands = seqloc::app::command_registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.order < b.order; });
  for (auto& c : commands) c.add(app);
  // `seqloc-bench scaling ...` is `seqloc bench scaling ...`; CLI11 takes arguments reversed.
  std::vector<std::string> args;
  for (int i = argc - 1; i >= 1; --i) args.emplace_back(argv[i]);
  args.emplace_back("bench");
  try {
    app.parse(args);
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
