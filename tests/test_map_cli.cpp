// The `seqloc build-map` and `seqloc map add|info` commands, run as a user runs them:
// exit codes, messages, and that nothing is written when a command fails.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "io/npy.hpp"
#include "maps/map_io.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

Result seqloc(const std::string& args) {
  Result r;
  const std::string cmd = std::string(SEQLOC_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string config() { return std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml"; }

void write_images(const fs::path& dir, std::size_t n, std::uint64_t seed) {
  fs::create_directories(dir);
  for (std::size_t i = 0; i < n; ++i)
    cv::imwrite((dir / ("img" + std::to_string(i) + ".png")).string(),
                test::random_image(48, 64, CV_8UC3, seed * 100 + i));
}

void write_poses(const std::string& path, std::size_t n, double x0) {
  std::ofstream out(path);
  out << "frame,x,y\n";
  for (std::size_t i = 0; i < n; ++i) out << i << "," << x0 + 2.0 * i << ",0\n";
}

bool has_leftovers(const fs::path& parent) {
  for (const auto& e : fs::directory_iterator(parent)) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp-") != std::string::npos || n.find(".old-") != std::string::npos) return true;
  }
  return false;
}

class MapCli : public ::testing::Test {
 protected:
  void SetUp() override {
    write_images(tmp_.path() / "a", 6, 1);
    write_images(tmp_.path() / "b", 5, 2);
    write_poses(tmp_.file("a.csv"), 6, 0.0);
    write_poses(tmp_.file("b.csv"), 5, 1.0);
  }
  std::string drives() const {
    return "--drive a=" + tmp_.file("a") + " --poses " + tmp_.file("a.csv") +
           " --condition day --drive b=" + tmp_.file("b") + " --poses " + tmp_.file("b.csv");
  }
  TempDir tmp_;
};

TEST_F(MapCli, BuildInfoAndAdd) {
  const std::string out = tmp_.file("m");
  Result r = seqloc("build-map --config " + config() + " " + drives() + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("built map"), std::string::npos) << r.output;
  r = seqloc("map info " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* s : {"descriptor: ldb 256 bits", "sequences: 2, frames: 11", "day",
                        "correspondences:", "manifest.yaml", "memory-mapped"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s << " in\n" << r.output;

  write_images(tmp_.path() / "c", 3, 3);
  r = seqloc("map add " + out + " --config " + config() + " --drive c=" + tmp_.file("c") +
             " --poses " + tmp_.file("a.csv") + " --condition night");
  ASSERT_NE(r.code, 0) << "a.csv names frames 3..5, which drive c does not have";
  EXPECT_NE(r.output.find("a.csv:5"), std::string::npos) << r.output;
  write_poses(tmp_.file("c.csv"), 3, 0.5);
  r = seqloc("map add " + out + " --config " + config() + " --drive c=" + tmp_.file("c") +
             " --poses " + tmp_.file("c.csv") + " --condition night");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("appended 1 drive"), std::string::npos) << r.output;
  const Map map = load_map(out);
  ASSERT_EQ(map.sequence_count(), 3u);
  EXPECT_EQ(map.sequence(2).condition(), "night");
  EXPECT_FALSE(has_leftovers(tmp_.path()));
}

TEST_F(MapCli, FailedBuildWritesNothing) {
  std::ofstream(tmp_.file("b/img3.png")) << "garbage";
  const std::string out = tmp_.file("m");
  const Result r = seqloc("build-map --config " + config() + " " + drives() + " --out " + out);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("drive 'b'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("img3.png"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(has_leftovers(tmp_.path()));
}

TEST_F(MapCli, SkipUnreadableRecordsTheSkippedImages) {
  std::ofstream(tmp_.file("b/img3.png")) << "garbage";
  const std::string out = tmp_.file("m");
  Result r = seqloc("build-map --config " + config() + " " + drives() + " --out " + out +
                    " --skip-unreadable");
  ASSERT_EQ(r.code, 0) << r.output;
  r = seqloc("map info " + out);
  EXPECT_NE(r.output.find("skipped"), std::string::npos);
  EXPECT_NE(r.output.find("img3.png"), std::string::npos) << r.output;
  EXPECT_EQ(load_map(out).sequence(1).size(), 4u);
}

TEST_F(MapCli, AddWithAnotherDescriptorIsRefusedAndChangesNothing) {
  const std::string out = tmp_.file("m");
  ASSERT_EQ(seqloc("build-map --config " + config() + " " + drives() + " --out " + out).code, 0);
  const std::uint32_t before = file_crc32(out + "/manifest.yaml");
  std::ifstream in(config());
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("ldb_bits: even256"), 17, "ldb_bits: full");
  std::ofstream(tmp_.file("full.yaml")) << text;
  write_images(tmp_.path() / "c", 2, 3);
  const Result r = seqloc("map add " + out + " --config " + tmp_.file("full.yaml") +
                          " --drive c=" + tmp_.file("c"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("differs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1386"), std::string::npos) << r.output;
  EXPECT_EQ(file_crc32(out + "/manifest.yaml"), before);
}

TEST_F(MapCli, ExistingMapNeedsForce) {
  const std::string out = tmp_.file("m");
  ASSERT_EQ(seqloc("build-map --config " + config() + " " + drives() + " --out " + out).code, 0);
  Result r =
      seqloc("build-map --config " + config() + " --drive a=" + tmp_.file("a") + " --out " + out);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  r = seqloc("build-map --config " + config() + " --drive a=" + tmp_.file("a") + " --out " + out +
             " --force");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(load_map(out).sequence_count(), 1u);
  EXPECT_FALSE(has_leftovers(tmp_.path()));
}

TEST_F(MapCli, PerDriveOptionsFollowTheirDrive) {
  const Result r = seqloc("build-map --config " + config() + " --poses " + tmp_.file("a.csv") +
                          " --drive a=" + tmp_.file("a") + " --out " + tmp_.file("m"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("--poses comes before any --drive"), std::string::npos) << r.output;
  const Result twice =
      seqloc("build-map --config " + config() + " --drive a=" + tmp_.file("a") + " --poses " +
             tmp_.file("a.csv") + " --poses " + tmp_.file("b.csv") + " --out " + tmp_.file("m"));
  EXPECT_EQ(twice.code, 1);
  EXPECT_NE(twice.output.find("given twice for drive 'a'"), std::string::npos) << twice.output;
  const Result bad = seqloc("build-map --config " + config() + " --drive " + tmp_.file("a") +
                            " --out " + tmp_.file("m"));
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find("expected NAME=PATH"), std::string::npos) << bad.output;
}

TEST_F(MapCli, ConfigWithoutTheMapKeyIsAnError) {
  std::ofstream(tmp_.file("c.yaml")) << "descriptor:\n  method: ldb\n  channels: [grey]\n"
                                        "  ldb_bits: even256\n  group: 1\nmap:\n  radius: 3\n";
  const Result r = seqloc("build-map --config " + tmp_.file("c.yaml") +
                          " --drive a=" + tmp_.file("a") + " --out " + tmp_.file("m"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("c.yaml: map"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("unknown key 'radius'"), std::string::npos) << r.output;
}

TEST_F(MapCli, InfoVerifiesChecksumsUnlessTold) {
  const std::string out = tmp_.file("m");
  ASSERT_EQ(seqloc("build-map --config " + config() + " " + drives() + " --out " + out).code, 0);
  {
    std::fstream io(out + "/a.frames.csv", std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(30);
    io.put('#');
  }
  Result r = seqloc("map info " + out);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("a.frames.csv: checksum mismatch"), std::string::npos) << r.output;
  r = seqloc("map info " + out + " --no-verify");
  EXPECT_EQ(r.code, 0) << r.output;  // the changed byte is inside a path
  EXPECT_NE(r.output.find("checksum"), std::string::npos) << "says the checksums were skipped";
}

// Two drives of 64-d floats (a.npy: 3000 frames, b.npy: 500) and queries along a's frames
// 1000-1199 (q.npy), for the compact-storage CLI tests.
void write_float_drives(const TempDir& dir) {
  const DescriptorMatrix a = test::unit_vectors(3'000, 64, 41), b = test::unit_vectors(500, 64, 42);
  write_npy(dir.file("a.npy"), a);
  write_npy(dir.file("b.npy"), b);
  DescriptorMatrix q = DescriptorMatrix::floats(200, 64);
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (std::size_t d = 0; d < 64; ++d) q.mutable_vec(i)[d] = a.vec(1000 + i)[d] + 0.001f;
  write_npy(dir.file("q.npy"), q);
}

// build-map --float16: a version 2 map of float16 descriptors (map info says so), a drive
// added by `map add` converted, and localize answering on it as on the float32 map.
TEST(MapCliFloat16, BuildInfoAddAndLocalize) {
  TempDir dir;
  write_float_drives(dir);
  const std::string def = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
  auto run = [&](const std::string& args) { return test::run_seqloc(args, dir); };
  auto r = run("build-map --external --float16 --config '" + def +
               "' --drive a=a.npy --correspondences none --out m16");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("build-map --external --config '" + def + "' --drive a=a.npy --correspondences none --out m32");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(fs::file_size(dir.file("m16/a.descriptors.npy")) * 2,
            fs::file_size(dir.file("m32/a.descriptors.npy")) + 128)  // the same 128-byte header
      << "float16 rows are half the bytes";
  r = run("map info m16");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(format 2)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stored as float16"), std::string::npos) << r.out;
  r = run("map add m16 --config '" + def + "' --drive b=b.npy --correspondences none");
  ASSERT_EQ(r.code, 0) << r.out;
  const Map back = load_map(dir.file("m16"));
  ASSERT_EQ(back.sequence_count(), 2u);
  EXPECT_TRUE(back.sequence(1).descriptors().is_float16());
  r = run("localize --map m16 --query q.npy --config '" + def + "' --out r16.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("localize --map m32 --query q.npy --config '" + def + "' --out r32.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string r16 = test::slurp(dir.file("r16.csv"));
  EXPECT_NE(r16.find("\n0,a,1000,real"), std::string::npos) << r16.substr(0, 300);
  EXPECT_NE(r16.find("\n199,a,1199,real"), std::string::npos);
  // --float16 is for float descriptors: binary codes are refused with a message.
  write_npy(dir.file("codes.npy"), test::random_codes(100, 256, 43));
  r = run("build-map --external --float16 --config '" + def +
          "' --drive c=codes.npy --correspondences none --out bad");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("float16 storage is for float descriptors"), std::string::npos) << r.out;
}

// build-map --pq M: a version 3 map of PQ codes (map info says so), a drive added by
// `map add` encoded with the map's codebook, localize answering on it; bad uses refused.
TEST(MapCliPq, BuildInfoAddAndLocalize) {
  TempDir dir;
  write_float_drives(dir);
  const std::string def = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
  auto run = [&](const std::string& args) { return test::run_seqloc(args, dir); };
  auto r = run("build-map --external --pq 16 --config '" + def +
               "' --drive a=a.npy --correspondences none --out mpq");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("PQ codes: 16 bytes a frame (float32: 256)"), std::string::npos) << r.out;
  EXPECT_EQ(fs::file_size(dir.file("mpq/a.descriptors.npy")), 128u + 3'000 * 16);
  r = run("map info mpq");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(format 3)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("stored as PQ codes of 16 bytes"), std::string::npos) << r.out;
  r = run("map add mpq --config '" + def + "' --drive b=b.npy --correspondences none");
  ASSERT_EQ(r.code, 0) << r.out;
  const Map back = load_map(dir.file("mpq"));
  ASSERT_EQ(back.sequence_count(), 2u);
  EXPECT_TRUE(back.sequence(1).descriptors().is_pq());
  EXPECT_EQ(back.sequence(1).descriptors().pq_codebook(), back.pq());
  r = run("localize --map mpq --query q.npy --config '" + def + "' --out rpq.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string rpq = test::slurp(dir.file("rpq.csv"));
  EXPECT_NE(rpq.find("\n0,a,1000,real"), std::string::npos) << rpq.substr(0, 300);
  EXPECT_NE(rpq.find("\n199,a,1199,real"), std::string::npos);
  // Block counts that do not divide the dimension, binary codes, and with --float16.
  r = run("build-map --external --pq 5 --config '" + def +
          "' --drive a=a.npy --correspondences none --out bad");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("5 blocks do not divide float 64"), std::string::npos) << r.out;
  write_npy(dir.file("codes.npy"), test::random_codes(100, 256, 43));
  r = run("build-map --external --pq 8 --config '" + def +
          "' --drive c=codes.npy --correspondences none --out bad");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("PQ codes are for float descriptors"), std::string::npos) << r.out;
  r = run("build-map --external --pq 8 --float16 --config '" + def +
          "' --drive a=a.npy --correspondences none --out bad");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("excludes"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("bad")));
}

}  // namespace
}  // namespace seqloc
