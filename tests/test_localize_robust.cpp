// `seqloc localize` when frames fail and inputs are hostile: an unreadable, empty or
// undecodable frame is a hidden row with a warning and the stream goes on (--strict stops);
// outputs that would clobber each other and picture types OpenCV cannot write are refused
// before the run; truth poses with huge frame numbers cost their rows, not the numbers.
#include <gtest/gtest.h>

#include <filesystem>
#include <algorithm>
#include <fstream>
#include <random>

#include "runs/online_run.hpp"
#include "runs/results.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
using test::CommandRun;

class LocalizeRobust : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    CommandRun s = test::run_seqloc(
        "synth --out drives --seed 5 --traversals day,rain --frames 40 --size 96x72", *dir_);
    ASSERT_EQ(s.code, 0) << s.out;
    s = test::run_seqloc("build-map --config '" + kConfig +
                             "' --drive day=drives/day --poses drives/day/poses.csv --out map",
                         *dir_);
    ASSERT_EQ(s.code, 0) << s.out;
    // A query list: rain frames with a missing file, an empty file and a text file named
    // .png among them (stream indices 5, 12 and 13), and the broken list's good twin.
    std::ofstream(dir_->file("empty.png")).flush();
    std::ofstream(dir_->file("text.png")) << "not an image\n";
    std::ofstream list(dir_->file("bad.txt")), good(dir_->file("good.txt"));
    for (std::size_t i = 0; i < 40; ++i) {
      char name[64];
      std::snprintf(name, sizeof name, "drives/rain/frame_%06zu.png", i);
      good << name << "\n";
      if (i == 5) list << "drives/rain/no_such_frame.png\n";  // stream index 5
      if (i == 11) list << "empty.png\n" << "text.png\n";     // 12 and 13
      list << name << "\n";
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static test::TempDir* dir_;
};
test::TempDir* LocalizeRobust::dir_ = nullptr;

TEST_F(LocalizeRobust, BadFramesAreHiddenRowsAndTheStreamGoesOn) {
  const CommandRun r = test::run_seqloc(
      "localize --map map --query bad.txt --config '" + kConfig + "' --out bad.csv", *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: query 5 not answered (hidden): drives/rain/no_such_frame.png: "
                       "no such file"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("warning: query 12 not answered (hidden): empty.png"), std::string::npos);
  EXPECT_NE(r.out.find("warning: query 13 not answered (hidden): text.png"), std::string::npos);
  EXPECT_NE(r.out.find("43 queries:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("3 frame(s) could not be read or described"), std::string::npos) << r.out;
  for (const char* file : {"bad.csv", "bad.final.csv"}) {
    const auto rows = read_results(dir_->file(file));
    ASSERT_EQ(rows.size(), 43u) << file;
    for (std::size_t q = 0; q < rows.size(); ++q) {
      EXPECT_EQ(rows[q].query, q) << file;
      const bool bad = q == 5 || q == 12 || q == 13;
      EXPECT_EQ(rows[q].failed, bad) << file << " " << q;
      if (bad) {
        EXPECT_FALSE(rows[q].real);
      }
    }
  }
  const std::string text = test::slurp(dir_->file("bad.csv"));
  EXPECT_NE(text.find("\n5,,,hidden,,,,,\n"), std::string::npos) << text;

  // The good frames get the answers they get without the bad ones in between.
  const CommandRun g = test::run_seqloc(
      "localize --map map --query good.txt --config '" + kConfig + "' --out good.csv", *dir_);
  ASSERT_EQ(g.code, 0) << g.out;
  const auto good = read_results(dir_->file("good.final.csv"));
  const auto bad = read_results(dir_->file("bad.final.csv"));
  std::size_t b = 0;
  for (const auto& row : good) {
    while (bad[b].failed) ++b;
    EXPECT_EQ(bad[b].real, row.real);
    EXPECT_EQ(bad[b].frame, row.frame);
    ++b;
  }
}

TEST_F(LocalizeRobust, StrictStopsAtTheFirstBadFrame) {
  const CommandRun r = test::run_seqloc(
      "localize --strict --map map --query bad.txt --config '" + kConfig + "' --out s.csv", *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("drives/rain/no_such_frame.png: no such file"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("internal error"), std::string::npos) << r.out;
}

TEST_F(LocalizeRobust, OutputsThatWouldClobberEachOtherAreRefusedBeforeTheRun) {
  CommandRun r = test::run_seqloc("localize --map map --query good.txt --config '" + kConfig +
                                      "' --out same.csv --final same.csv",
                                  *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--final same.csv is the --out file"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_->file("same.csv")));
  r = test::run_seqloc("localize --map map --query good.txt --config '" + kConfig +
                           "' --out p.csv --picture p.xyz",
                       *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("p.xyz: cannot write a picture of this type"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_->file("p.csv")));  // refused before the run
  r = test::run_seqloc("localize --map map --query good.txt --config '" + kConfig +
                           "' --out r.csv --truth-radius nan",
                       *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--truth-radius"), std::string::npos) << r.out;
}

TEST_F(LocalizeRobust, TruthPosesWithHugeFrameNumbersCostTheirRows) {
  std::ofstream(dir_->file("huge.csv")) << "frame,x,y\n0,0,0\n300000000,1,1\n1000000000000,2,2\n";
  const CommandRun r = test::run_seqloc("localize --map map --query good.txt --config '" +
                                            kConfig + "' --out t.csv --truth-poses huge.csv",
                                        *dir_);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("accuracy online"), std::string::npos) << r.out;
}

TEST_F(LocalizeRobust, ThePictureOfAStreamLongerThanItsRowsIsDownsampled) {
  // 40 frames 60 times over: 2400 queries, more than the picture's 2000 rows.
  {
    std::ofstream list(dir_->file("long.txt"));
    const std::string good = test::slurp(dir_->file("good.txt"));
    for (int i = 0; i < 60; ++i) list << good;
  }
  const CommandRun r = test::run_seqloc("localize --map map --query long.txt --config '" +
                                            kConfig + "' --out l.csv --picture l.png",
                                        *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 queries a row"), std::string::npos) << r.out;
  EXPECT_EQ(read_results(dir_->file("l.final.csv")).size(), 2400u);
}

// A PNG header claiming 100000 x 100000 pixels as a query frame: one hidden row (OpenCV's
// size limit refuses it), not an "internal error".
TEST_F(LocalizeRobust, AHugePngHeaderIsOneBadFrame) {
  auto be32 = [](std::string& s, std::uint32_t v) {
    for (int k = 3; k >= 0; --k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
  };
  std::string ihdr = "IHDR";
  be32(ihdr, 100000);
  be32(ihdr, 100000);
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);
  std::string png = "\x89PNG\r\n\x1a\n";
  be32(png, 13);
  png += ihdr;
  be32(png, 0);  // CRC (wrong; decoders refuse either way)
  std::ofstream(dir_->file("huge.png"), std::ios::binary) << png;
  std::ofstream(dir_->file("huge.txt")) << "drives/rain/frame_000000.png\nhuge.png\n"
                                        << "drives/rain/frame_000001.png\n";
  const CommandRun r = test::run_seqloc(
      "localize --map map --query huge.txt --config '" + kConfig + "' --out h.csv", *dir_);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: query 1 not answered (hidden): huge.png"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("internal error"), std::string::npos) << r.out;
  const auto rows = read_results(dir_->file("h.csv"));
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(rows[1].failed);
}

TEST_F(LocalizeRobust, SynthRefusesUnusableRouteSizes) {
  CommandRun r = test::run_seqloc("synth --out z --frames 0", *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--frames 0: expected at least 1 frame"), std::string::npos) << r.out;
  r = test::run_seqloc("synth --out z --route-length nan", *dir_);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("--route-length"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_->file("z")));
}

TEST(StreamingQuantiles, ExactForShortRunsCloseForLongOnes) {
  StreamingQuantiles few;
  for (double v : {5.0, 1.0, 3.0, 2.0, 4.0}) few.add(v);
  EXPECT_EQ(few.median(), 3.0);
  EXPECT_EQ(few.p99(), 5.0);
  StreamingQuantiles many;
  std::mt19937 rng(1);
  std::vector<double> v(200000);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(i);
  std::shuffle(v.begin(), v.end(), rng);
  for (double x : v) many.add(x);
  EXPECT_EQ(many.count(), v.size());
  EXPECT_NEAR(many.median(), 100000, 2000);
  EXPECT_NEAR(many.p95(), 190000, 2000);
  EXPECT_NEAR(many.p99(), 198000, 1000);
}

}  // namespace
}  // namespace seqloc
