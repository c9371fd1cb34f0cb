// The speed model (configs/speeds.yaml) end to end through the command line on the real
// Nordland images in ../shared/data: the winter drive played at speeds 0.5 - 3 against the
// summer map, and the whole winter drive against a map of summer frames 1-1200 (the rest is
// off the map). Thresholds a little under the measured numbers (docs/graph-search.md).
// Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/speeds.yaml";

struct Row {
  bool real = false;
  long frame = -1;
};

// The online answers of a results CSV (query,sequence,frame,state,...).
std::vector<Row> read_answers(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string query, sequence, frame, state;
    std::getline(ss, query, ',');
    std::getline(ss, sequence, ',');
    std::getline(ss, frame, ',');
    std::getline(ss, state, ',');
    Row r;
    r.real = state == "real";
    if (!frame.empty()) r.frame = std::stol(frame);
    rows.push_back(r);
  }
  return rows;
}

void write_list(const std::string& path, const std::vector<std::string>& images) {
  std::ofstream out(path);
  for (const auto& p : images) out << p << "\n";
}

TEST(RealData, SpeedModelHoldsEverySpeedAndAnswersNoMatchOffTheMap) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  test::TempDir dir;
  const auto summer = list_images(base + "/summer");
  const auto winter = list_images(base + "/winter");
  ASSERT_EQ(summer.size(), winter.size());
  write_list(dir.file("summer1200.txt"),
             std::vector<std::string>(summer.begin(), summer.begin() + 1200));
  ASSERT_EQ(test::run_seqloc("build-map --config '" + kConfig + "' --drive summer='" + base +
                                 "/summer' --out map",
                             dir)
                .code,
            0);
  ASSERT_EQ(test::run_seqloc("build-map --config '" + kConfig +
                                 "' --drive summer=summer1200.txt --out map1200",
                             dir)
                .code,
            0);

  // Measured: 0.984 / 0.976 / 0.981 / 0.962 / 0.956.
  const std::vector<std::pair<double, double>> speeds = {
      {1.0, 0.975}, {0.5, 0.965}, {1.5, 0.97}, {2.0, 0.95}, {3.0, 0.945}};
  for (const auto& [s, bar] : speeds) {
    std::vector<std::string> images;
    std::vector<long> truth;
    for (std::size_t k = 0;; ++k) {
      const std::size_t f = static_cast<std::size_t>(std::floor(static_cast<double>(k) * s));
      if (f >= winter.size()) break;
      images.push_back(winter[f]);
      truth.push_back(static_cast<long>(f));
    }
    const std::string list = "q" + std::to_string(static_cast<int>(s * 10)) + ".txt";
    write_list(dir.file(list), images);
    const auto r = test::run_seqloc(
        "localize --map map --query " + list + " --config '" + kConfig + "' --out r.csv", dir);
    ASSERT_EQ(r.code, 0) << r.out;
    const auto rows = read_answers(dir.file("r.csv"));
    ASSERT_EQ(rows.size(), truth.size());
    std::size_t right = 0;
    for (std::size_t q = 0; q < rows.size(); ++q)
      right += rows[q].real && std::labs(rows[q].frame - truth[q]) <= 1;
    const double acc = static_cast<double>(right) / static_cast<double>(rows.size());
    std::printf("speed %.1f: online accuracy %.3f\n", s, acc);
    EXPECT_GE(acc, bar) << "speed " << s;
  }

  // Off the map: measured on-map right 0.976, off-map answered "no match" 0.971.
  const auto r = test::run_seqloc("localize --map map1200 --query '" + base +
                                      "/winter' --config '" + kConfig + "' --out off.csv",
                                  dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto rows = read_answers(dir.file("off.csv"));
  ASSERT_EQ(rows.size(), winter.size());
  std::size_t on_right = 0, off_hidden = 0;
  for (std::size_t q = 0; q < rows.size(); ++q) {
    if (q < 1200)
      on_right += rows[q].real && std::labs(rows[q].frame - static_cast<long>(q)) <= 1;
    else
      off_hidden += !rows[q].real;
  }
  const double on = on_right / 1200.0;
  const double off = static_cast<double>(off_hidden) / static_cast<double>(rows.size() - 1200);
  std::printf("map of summer 1-1200: on-map right %.3f, off-map \"no match\" %.3f\n", on, off);
  EXPECT_GE(on, 0.965);
  EXPECT_GE(off, 0.95);
}

}  // namespace
}  // namespace seqloc
