// scripts/results.py, the generator of docs/results.md, end to end on ../shared/data into a
// temporary folder: it runs, writes the page and its pictures, and the page says the graph
// search beats exhaustive single-image search on both data sets (issue 6's requirement,
// computed from the numbers, not written by hand), with the robustness table (speeds, a map
// of part of the line, the synthetic matrix). FAB-MAP runs on Corridor only here (its
// Nordland training and words take minutes). Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <vector>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(ResultsScript, RegeneratesThePageFromSharedData) {
  const std::string data = test::shared_dir() + "/data";
  if (!std::filesystem::exists(data + "/nordland_summer_winter") ||
      !std::filesystem::exists(data + "/corridor"))
    GTEST_SKIP() << "no " << data << " (../shared absent): results script not run";
  test::TempDir dir;
  const std::string cmd = "/usr/bin/python3 '" + std::string(SEQLOC_SOURCE_DIR) +
                          "/scripts/results.py' --seqloc '" + SEQLOC_BINARY + "' --shared '" +
                          test::shared_dir() + "' --work '" + dir.file("work") + "' --docs '" +
                          dir.path().string() + "' --fabmap-sets corridor > '" +
                          dir.file("log.txt") + "' 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_EQ(WEXITSTATUS(status), 0) << test::slurp(dir.file("log.txt"));
  const std::string md = test::slurp(dir.file("results.md"));
  ASSERT_FALSE(md.empty());
  for (const char* s : {"## Nordland", "## Corridor", "| graph |", "| exact |", "| fi |",
                        "| seqslam (centred) |", "| ablem (L = 80) |", "**Calibration**",
                        "| fabmap (grey) |", "| fabmap colour stack, grouped |",
                        "| graph on FAB-MAP costs (-log p) |", "**FAB-MAP 2.0**",
                        "## Robustness", "| Nordland, speed 1 | graph |",
                        "| Nordland, speed 0.5 | exact |", "| Nordland, speed 1.5 | graph |",
                        "| Nordland, speed 2 | graph |", "| Nordland, speed 3 | graph |",
                        "| Nordland, map summer 1-1200, winter 1-1788 | graph | 1788 | 588 |",
                        "| synthetic matrix | graph | 2000 | 200 |"})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  // Each of the four detours' rows (returns at four places) carries the detour's own "no
  // match" and the sequence detector's queries to recover (13 columns, both numbers).
  for (const char* d :
       {"queries 151-350", "queries 401-600", "queries 701-900", "queries 951-1150"}) {
    const std::string key =
        std::string("| Nordland, map summer 1-1200, winter 1-1788, detour: ") + d;
    const std::size_t at = md.find(key);
    ASSERT_NE(at, std::string::npos) << d;
    const std::string line = md.substr(at, md.find('\n', at) - at);
    std::vector<std::string> cells;
    for (std::size_t a = 1, b; (b = line.find('|', a)) != std::string::npos; a = b + 1)
      cells.push_back(line.substr(a, b - a));
    ASSERT_EQ(cells.size(), 13u) << line;
    EXPECT_NE(cells[6], " - ") << line;
    EXPECT_NE(cells[10], " - ") << line;
  }
  // Both data sets: "the graph beats it" (exhaustive search), never "does NOT beat".
  std::size_t beats = 0;
  for (std::size_t at = md.find("the graph beats it"); at != std::string::npos;
       at = md.find("the graph beats it", at + 1))
    ++beats;
  EXPECT_EQ(beats, 2u) << md;
  EXPECT_EQ(md.find("does NOT beat"), std::string::npos);
  for (const char* p : {"results/nordland/pr.png", "results/nordland/accuracy.png",
                        "results/nordland/matrix.jpg", "results/corridor/pr.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.file(p))) << p;
}

}  // namespace
}  // namespace seqloc
