// The command line end to end, as a user runs it: synth -> build-map -> localize (images,
// descriptors, a cost matrix) -> map link; and the bad-input messages of each.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "io/npy.hpp"
#include "maps/map_io.hpp"
#include "runs/results.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kSeqloc = SEQLOC_BINARY;
const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

using test::CommandRun;
CommandRun run(const std::string& args, const test::TempDir& dir) {
  return test::run_seqloc(args, dir);
}

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    const CommandRun s =
        run("synth --out drives --seed 3 --traversals day,dusk,rain --frames 200", *dir_);
    ASSERT_EQ(s.code, 0) << s.out;
    const CommandRun b =
        run("build-map --config '" + kConfig +
                "' --drive day=drives/day --poses drives/day/poses.csv"
                " --drive dusk=drives/dusk --poses drives/dusk/poses.csv --out map",
            *dir_);
    ASSERT_EQ(b.code, 0) << b.out;
  }
  static void TearDownTestSuite() { delete dir_; }
  static test::TempDir* dir_;
};
test::TempDir* Cli::dir_ = nullptr;

TEST_F(Cli, LocalizesAnImageFolderAndWritesTheResultsContract) {
  const CommandRun r =
      run("localize --map map --query drives/rain --config '" + kConfig +
              "' --out res.csv --truth-poses drives/rain/poses.csv --picture pic.png",
          *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("accuracy online"), std::string::npos) << r.out;
  const auto rows = read_results(dir_->file("res.csv"));
  ASSERT_EQ(rows.size(), 200u);
  std::size_t matched = 0;
  for (std::size_t q = 0; q < rows.size(); ++q) {
    EXPECT_EQ(rows[q].query, q);
    if (rows[q].real) {
      ++matched;
      EXPECT_TRUE(rows[q].sequence == "day" || rows[q].sequence == "dusk") << rows[q].sequence;
      EXPECT_GE(rows[q].frame, 0);
    } else {
      EXPECT_TRUE(rows[q].sequence.empty());
      EXPECT_EQ(rows[q].frame, -1);
    }
  }
  EXPECT_GT(matched, 150u);
  const auto final_rows = read_results(dir_->file("res.final.csv"));
  EXPECT_EQ(final_rows.size(), 200u);
  EXPECT_TRUE(std::filesystem::exists(dir_->file("pic.png")));
}

TEST_F(Cli, SameInputsGiveTheSameOutputs) {
  for (const char* out : {"a.csv", "b.csv"}) {
    const CommandRun r = run(
        "localize --map map --query drives/rain --config '" + kConfig + "' --out " + out, *dir_);
    ASSERT_EQ(r.code, 0) << r.out;
  }
  auto slurp = [&](const char* f) {
    std::ifstream in(dir_->file(f));
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  // Everything but the evaluations column is decided by the inputs alone; so is that one.
  EXPECT_EQ(slurp("a.csv"), slurp("b.csv"));
  EXPECT_EQ(slurp("a.final.csv"), slurp("b.final.csv"));
}

TEST_F(Cli, LocalizesPathsFromStandardInputAndDescriptorFiles) {
  // "-": image paths on standard input, as a camera process would feed them.
  std::ofstream(dir_->file("list.txt"))
      << "drives/rain/frame_000010.png\ndrives/rain/frame_000011.png\n";
  const std::string cmd = "cd '" + dir_->path().string() + "' && '" + kSeqloc +
                          "' localize --map map --query - --config '" + kConfig +
                          "' --out stdin.csv < list.txt > /dev/null 2>&1";
  ASSERT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0);
  EXPECT_EQ(read_results(dir_->file("stdin.csv")).size(), 2u);
  // .npy descriptors computed elsewhere (here by seqloc describe).
  ASSERT_EQ(
      run("describe --config '" + kConfig + "' --images drives/rain --out rain.npy", *dir_).code,
      0);
  const CommandRun r =
      run("localize --map map --query rain.npy --config '" + kConfig + "' --out npy.csv", *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_results(dir_->file("npy.csv")).size(), 200u);
}

TEST_F(Cli, LocalizesAVideoFile) {
  // The rain drive as a video (every frame), localized with --every 2.
  const std::string video = dir_->file("rain.avi");
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(160, 120));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 60; ++i) {
      char name[64];
      std::snprintf(name, sizeof name, "drives/rain/frame_%06d.png", i);
      w.write(cv::imread(dir_->file(name)));
    }
  }
  const CommandRun r = run(
      "localize --map map --query rain.avi --every 2 --config '" + kConfig + "' --out video.csv",
      *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_results(dir_->file("video.csv")).size(), 30u);
  std::ofstream(dir_->file("broken.avi")) << "not a video";
  const CommandRun bad =
      run("localize --map map --query broken.avi --config '" + kConfig + "' --out b.csv", *dir_);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("broken.avi"), std::string::npos) << bad.out;
}

TEST_F(Cli, RunsOnAPrecomputedMatrix) {
  // 50 queries x 120 references, similarities high on the diagonal from reference 30.
  std::vector<float> sim(50 * 120);
  for (std::size_t q = 0; q < 50; ++q)
    for (std::size_t j = 0; j < 120; ++j)
      sim[q * 120 + j] = 0.2f + 0.2f * static_cast<float>((q * 31 + j * 17) % 7) / 7.f +
                         (j == 30 + q ? 0.6f : 0.f);
  write_npy_matrix(dir_->file("sim.npy"), sim.data(), 50, 120);
  const CommandRun r = run(
      "localize --matrix sim.npy --matrix-values similarity --config '" + kConfig + "' --out m.csv",
      *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto rows = read_results(dir_->file("m.csv"));
  ASSERT_EQ(rows.size(), 50u);
  for (std::size_t q = 0; q < 50; ++q) {
    EXPECT_TRUE(rows[q].real) << q;
    EXPECT_EQ(rows[q].frame, static_cast<long long>(30 + q)) << q;
    EXPECT_EQ(rows[q].sequence, "matrix");
  }
}

TEST_F(Cli, LinksSequencesByAppearance) {
  // A map of the two drives without positions has no correspondences; map link finds them
  // and they agree with the positions: linked frames lie within 10 m of each other.
  ASSERT_EQ(run("build-map --config '" + kConfig +
                    "' --drive day=drives/day --drive dusk=drives/dusk --out blind",
                *dir_)
                .code,
            0);
  EXPECT_EQ(load_map(dir_->file("blind")).correspondence_count(), 0u);
  const CommandRun r = run("map link blind --config '" + kConfig + "'", *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  const Map linked = load_map(dir_->file("blind"));
  const Map truth = load_map(dir_->file("map"));
  ASSERT_GT(linked.correspondence_count(), 100u);
  std::size_t near = 0;
  for (const Correspondence& c : linked.correspondences()) {
    const Position a = truth.sequence(c.a.sequence).position(c.a.frame);
    const Position b = truth.sequence(c.b.sequence).position(c.b.frame);
    near += std::hypot(a.x - b.x, a.y - b.y) <= 10.0;
  }
  EXPECT_GT(static_cast<double>(near) / static_cast<double>(linked.correspondence_count()), 0.8);
}

TEST_F(Cli, BadInputGivesAClearMessageAndExitCode) {
  CommandRun r = run(
      "localize --map nowhere --query drives/rain --config '" + kConfig + "' --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("nowhere"), std::string::npos) << r.out;
  r = run("localize --map map --query drives/missing --config '" + kConfig + "' --out x.csv",
          *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("drives/missing"), std::string::npos) << r.out;
  std::ofstream(dir_->file("bad.yaml")) << "descriptor: {method: ldb}\n";
  r = run("localize --map map --query drives/rain --config bad.yaml --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("bad.yaml"), std::string::npos) << r.out;
  // A descriptor file of another size than the map's.
  std::vector<float> v(3 * 7, 0.5f);
  write_npy_matrix(dir_->file("wrong.npy"), v.data(), 3, 7);
  r = run("localize --map map --query wrong.npy --config '" + kConfig + "' --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("7 dims"), std::string::npos) << r.out;
  r = run("localize --map map --query camera:97 --config '" + kConfig + "' --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("camera:97"), std::string::npos) << r.out;
  r = run("localize --map map --query camera:front --config '" + kConfig + "' --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("camera:N"), std::string::npos) << r.out;
  r = run("localize --matrix nothing.npy --config '" + kConfig + "' --out x.csv", *dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("nothing.npy"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace seqloc

namespace seqloc {
namespace {

// `seqloc describe --json`: written by nlohmann::json, so Python's json reads it, a skipped
// image's path with a quote in it included.
TEST(DescribeCli, JsonSummaryIsReadByPythonsJson) {
  test::TempDir dir;
  ASSERT_EQ(test::run_seqloc("synth --out d --seed 3 --traversals day --frames 6", dir).code, 0);
  std::ofstream(dir.file("d/day/bad\"name.png")) << "not an image";
  const test::CommandRun r =
      test::run_seqloc("describe --config '" + std::string(SEQLOC_SOURCE_DIR) +
                           "/configs/default.yaml' --images d/day --skip-unreadable --json s.json",
                       dir);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ofstream(dir.file("check.py")) << R"(import json
with open("s.json") as f:
    j = json.load(f)
assert list(j) == ["images", "described", "descriptors", "seconds", "spec", "skipped",
                   "mean_distance_consecutive", "mean_distance_random"], list(j)
assert j["images"] == 7 and j["described"] == 6 and j["descriptors"] == 6, j
assert len(j["skipped"]) == 1 and j["skipped"][0].endswith('bad"name.png'), j["skipped"]
assert all(isinstance(v, str) for v in j["spec"].values()) and j["spec"]
assert j["mean_distance_random"] > 0
print("ok")
)";
  const std::string cmd = "cd '" + dir.path().string() + "' && /usr/bin/python3 check.py > py.txt 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << test::slurp(dir.file("py.txt"));
  EXPECT_EQ(test::slurp(dir.file("py.txt")), "ok\n");
}

}  // namespace
}  // namespace seqloc
