// `seqloc eval` robustness rows end to end: on a synthetic similarity matrix of `seqloc
// synth matrix` (eval --matrix, localize --matrix), and on a small subset of the real
// Nordland images in ../shared/data (the first 300 summer frames as the map, 450 winter
// frames as the query: the last 150 lie beyond the map; a detour of winter frames from
// another part of the line). Structure and bounds only: accuracy thresholds come with the
// search model of issue 11. The Nordland part skips when ../shared is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

using Row = std::map<std::string, std::string>;
// robustness.csv as rows keyed "stream/method".
std::map<std::string, Row> read_rows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> head;
  std::map<std::string, Row> rows;
  auto cells = [](const std::string& l) {
    std::vector<std::string> c;
    std::stringstream ss(l);
    std::string x;
    while (std::getline(ss, x, ',')) c.push_back(x);
    if (!l.empty() && l.back() == ',') c.push_back("");
    return c;
  };
  if (!std::getline(in, line)) return rows;
  head = cells(line);
  while (std::getline(in, line)) {
    const auto c = cells(line);
    EXPECT_EQ(c.size(), head.size()) << line;
    Row r;
    for (std::size_t i = 0; i < head.size() && i < c.size(); ++i) r[head[i]] = c[i];
    rows[r["stream"] + "/" + r["method"]] = r;
  }
  return rows;
}

double num(const Row& r, const std::string& k) { return std::stod(r.at(k)); }

// Bounds every row must keep; `queries` and `off_map` as the stream says.
void check_row(const Row& r, std::size_t queries, std::size_t off_map, std::size_t returns) {
  EXPECT_EQ(num(r, "queries"), queries);
  EXPECT_EQ(num(r, "off_map"), off_map);
  EXPECT_EQ(num(r, "on_map"), queries - off_map);
  for (const char* k : {"accuracy", "pr_auc", "recall_at_100_precision"}) {
    EXPECT_GE(num(r, k), 0.0) << k;
    EXPECT_LE(num(r, k), 1.0) << k;
  }
  EXPECT_GE(num(r, "on_map_right"), 0.0);
  EXPECT_LE(num(r, "on_map_right"), 1.0);
  if (off_map) {
    EXPECT_GE(num(r, "off_map_no_match"), 0.0);
    EXPECT_LE(num(r, "off_map_no_match"), 1.0);
  } else {
    EXPECT_EQ(r.at("off_map_no_match"), "");  // undefined without off-map queries
  }
  // The detour's own queries: a share for a detour stream, undefined for the others.
  if (r.at("stream").rfind("detour", 0) == 0) {
    EXPECT_GE(num(r, "detour_no_match"), 0.0);
    EXPECT_LE(num(r, "detour_no_match"), 1.0);
  } else {
    EXPECT_EQ(r.at("detour_no_match"), "") << r.at("stream");
  }
  EXPECT_EQ(num(r, "returns"), returns);
  if (returns) {
    EXPECT_LE(num(r, "recover_mean"), num(r, "recover_max"));
    EXPECT_LE(num(r, "recover_max"), queries - off_map);
    EXPECT_LE(num(r, "unrecovered"), returns);
    // The sequence detector's reference (single-sequence maps and matrices: all here).
    EXPECT_GE(num(r, "reference_recover"), 0.0);
    EXPECT_LE(num(r, "reference_recover"), queries - off_map);
    EXPECT_GE(num(r, "reference_window"), 1.0);
    EXPECT_LE(num(r, "reference_window"), 16.0);
  } else {
    EXPECT_EQ(r.at("recover_mean"), "");
    EXPECT_EQ(r.at("reference_recover"), "");
  }
}

TEST(EvalRobustCli, SyntheticMatrixSpeedsAndDetour) {
  test::TempDir dir;
  auto run = [&](const std::string& a) { return test::run_seqloc(a, dir); };
  const auto m =
      run("synth matrix --out sm --queries 300 --references 1500 --start 100 "
          "--detour-start 120 --detour-length 40 --resume 900 --segments 20:40");
  ASSERT_EQ(m.code, 0) << m.out;
  // Rows of background only, for the detour of eval.
  const auto bg =
      run("synth matrix --out bg --queries 60 --references 1500 --seed 9 "
          "--detour-start 0 --detour-length 60 --resume -1");
  ASSERT_EQ(bg.code, 0) << bg.out;
  const auto loc = run("localize --matrix sm/similarity.npy --matrix-values similarity --config '" +
                       kConfig + "' --out r.csv");
  ASSERT_EQ(loc.code, 0) << loc.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("r.csv")));
  const std::string common =
      "eval --matrix sm/similarity.npy --matrix-values similarity --gt sm/truth.csv "
      "--config '" +
      kConfig + "' --sweep-points 3 ";
  const auto e = run(common +
                     "--speeds 2,0.5 --detour 200:240,250:270 --detour-images bg/similarity.npy "
                     "--out ev");
  ASSERT_EQ(e.code, 0) << e.out;
  const auto rows = read_rows(dir.file("ev/robustness.csv"));
  ASSERT_EQ(rows.size(), 10u);
  for (const std::string mth : {"graph", "exact"}) {
    ASSERT_TRUE(rows.count("plain/" + mth)) << mth;
    check_row(rows.at("plain/" + mth), 300, 40, 1);
    // Speed 2: queries 0, 2, ..., 298; 20 of them in the detour 120..159.
    check_row(rows.at("speed 2/" + mth), 150, 20, 1);
    check_row(rows.at("speed 0.5/" + mth), 600, 80, 1);
    // The eval detour 200:240 adds a second stretch off the map and a second return.
    check_row(rows.at("detour 200:240/" + mth), 300, 80, 2);
    check_row(rows.at("detour 250:270/" + mth), 300, 60, 2);
    // The planted path stands far out of the background: a plain sequence detector tells
    // the place at the return itself or one query after it.
    EXPECT_LE(num(rows.at("plain/" + mth), "reference_recover"), 1.0) << mth;
  }
  const std::string json = test::slurp(dir.file("ev/report.json"));
  EXPECT_NE(json.find("\"robustness\": ["), std::string::npos);
  EXPECT_NE(json.find("\"stream\": \"detour 200:240\""), std::string::npos);
  EXPECT_NE(test::slurp(dir.file("ev/summary.md")).find("## Robustness"), std::string::npos);
  // Bad options: clear errors naming the option.
  for (const auto& [args, what] : std::vector<std::pair<std::string, std::string>>{
           {"--speeds 0", "--speeds"},
           {"--speeds -1.5", "--speeds"},
           {"--detour 240:200 --detour-images bg/similarity.npy", "--detour"},
           {"--detour 100:200 --detour-images bg/similarity.npy", "--detour-images"},
           {"--detour 100:120", "--detour-images"},
           {"--detour 100:120, --detour-images bg/similarity.npy", "--detour"},
           {"--methods fi", "--methods"}}) {
    const auto bad = run(common + args + " --out bad");
    EXPECT_EQ(bad.code, 1) << args;
    EXPECT_NE(bad.out.find(what), std::string::npos) << args << ": " << bad.out;
  }
}

TEST(EvalRobustCli, NordlandSubsetSpeedAndDetourRows) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer"))
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  test::TempDir dir;
  const auto summer = list_images(base + "/summer");
  const auto winter = list_images(base + "/winter");
  ASSERT_GE(winter.size(), 1100u);
  auto write_list = [&](const std::string& name, const std::vector<std::string>& all,
                        std::size_t first, std::size_t count) {
    std::ofstream out(dir.file(name));
    for (std::size_t i = first; i < first + count; ++i) out << all[i] << "\n";
  };
  write_list("map.txt", summer, 0, 300);
  write_list("query.txt", winter, 0, 450);
  write_list("detour.txt", winter, 1000, 60);  // a part of the line the map does not hold
  auto run = [&](const std::string& a) { return test::run_seqloc(a, dir); };
  const auto b = run("build-map --config '" + kConfig + "' --drive summer=map.txt --out map");
  ASSERT_EQ(b.code, 0) << b.out;
  const auto e = run("eval --map map --query query.txt --config '" + kConfig +
                     "' --gt align:1 --methods graph,exact,fi --sweep-points 3 --speeds 2 "
                     "--detour 100:150 --detour-images detour.txt --out ev");
  ASSERT_EQ(e.code, 0) << e.out;
  const auto rows = read_rows(dir.file("ev/robustness.csv"));
  ASSERT_EQ(rows.size(), 6u);  // graph and exact; fi makes no decision of its own
  for (const std::string mth : {"graph", "exact"}) {
    ASSERT_TRUE(rows.count("plain/" + mth)) << mth;
    // Queries 300..449 lie beyond the 300-frame map: off the map, no return.
    check_row(rows.at("plain/" + mth), 450, 150, 0);
    // Speed 2: frames 0, 2, ..., 448; those from 300 on are off the map.
    check_row(rows.at("speed 2/" + mth), 225, 75, 0);
    // The detour 100:150 adds 50 off-map queries and one return, at 150.
    check_row(rows.at("detour 100:150/" + mth), 450, 200, 1);
  }
  EXPECT_NE(test::slurp(dir.file("ev/summary.md")).find("| detour 100:150 | graph |"),
            std::string::npos);
  const auto few = run("eval --map map --query query.txt --config '" + kConfig +
                       "' --methods graph --detour 100:200 --detour-images detour.txt --out bad");
  EXPECT_EQ(few.code, 1);
  EXPECT_NE(few.out.find("--detour-images"), std::string::npos) << few.out;
  // Derived streams need a search that decides.
  const auto nosearch = run("eval --map map --query query.txt --config '" + kConfig +
                            "' --methods fi --speeds 2 --out bad2");
  EXPECT_EQ(nosearch.code, 1);
  EXPECT_NE(nosearch.out.find("--speeds"), std::string::npos) << nosearch.out;
}

}  // namespace
}  // namespace seqloc
