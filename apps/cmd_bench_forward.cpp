// `seqloc bench ARGS`: the benchmarks are their own program, seqloc-bench (bench/), built
// beside this one; the arguments go to it unchanged and it replaces this process (exec), so
// its output and exit code are the command's.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/command_registry.hpp"
#include "io/error.hpp"

namespace seqloc::app {
namespace {

[[noreturn]] void forward(const std::vector<std::string>& args) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::string bench = (ec ? std::filesystem::path(".") : self.parent_path()) / "seqloc-bench";
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(bench.c_str()));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(bench.c_str(), argv.data());
  throw make_error(bench, std::string("cannot run the benchmarks: ") + std::strerror(errno));
}

const RegisterCommand bench_command("bench", 90, [](CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "bench", "Benchmarks: scaling, kernels, graph, hashing, map, redis, fabmap, stream (runs "
               "seqloc-bench; seqloc bench --help lists the options)");
  cmd->prefix_command();  // everything after `bench` belongs to seqloc-bench
  cmd->allow_extras();
  cmd->set_help_flag();   // `seqloc bench --help` is seqloc-bench's help
  cmd->callback([cmd] { forward(cmd->remaining()); });
});

}  // namespace
}  // namespace seqloc::app
