// The descriptor section of the YAML config and LDB selection files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "features/descriptor_config.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

std::string write(const test::TempDir& dir, const std::string& name, const std::string& text) {
  const std::string p = dir.file(name);
  std::ofstream(p) << text;
  return p;
}

void expect_error(const std::string& path, const std::string& needle) {
  try {
    load_descriptor_config(path);
    FAIL() << "expected an error containing '" << needle << "'";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
  }
}

TEST(DescriptorConfig, ShippedDefaultConfigLoads) {
  const DescriptorConfig c =
      load_descriptor_config(std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml");
  EXPECT_EQ(c.method, "ldb");
  EXPECT_EQ(c.ldb_selection, default_ldb_selection());
  EXPECT_EQ(c.group, 1);
}

TEST(DescriptorConfig, ReadsEveryKey) {
  test::TempDir dir;
  const auto p =
      write(dir, "t.yaml",
            "descriptor:\n  method: thumbnail\n  channels: [grey, ii:0.48]\n"
            "  group: 3\n  thumbnail: {width: 32, height: 16, patch: 4, unit_norm: false}\n");
  const DescriptorConfig c = load_descriptor_config(p);
  EXPECT_EQ(c.method, "thumbnail");
  ASSERT_EQ(c.channels.size(), 2u);
  EXPECT_EQ(c.channels[1], ChannelSpec::invariant(0.48));
  EXPECT_EQ(c.group, 3);
  EXPECT_EQ(c.thumbnail.width, 32);
  EXPECT_EQ(c.thumbnail.patch, 4);
  EXPECT_FALSE(c.thumbnail.unit_norm);
}

TEST(DescriptorConfig, BadConfigsNameTheFileAndTheKey) {
  test::TempDir dir;
  expect_error(write(dir, "a.yaml",
                     "descriptor:\n  method: ldb\n  channels: [grey]\n  group: 1\n"
                     "  ldb_bits: even256\n  colour: yes\n"),
               "unknown key 'colour'");
  expect_error(write(dir, "b.yaml", "descriptor:\n  method: ldb\n  channels: [grey]\n  group: 1\n"),
               "missing key 'ldb_bits'");
  expect_error(
      write(dir, "c.yaml", "descriptor:\n  method: surf\n  channels: [grey]\n  group: 1\n"),
      "unknown method 'surf'");
  expect_error(write(dir, "d.yaml",
                     "descriptor:\n  method: ldb\n  channels: [uv]\n  group: 1\n"
                     "  ldb_bits: even256\n"),
               "unknown channel 'uv'");
  expect_error(write(dir, "e.yaml",
                     "descriptor:\n  method: ldb\n  channels: [grey]\n  group: two\n"
                     "  ldb_bits: even256\n"),
               "group");
  expect_error(write(dir, "f.yaml", "descriptor: [\n"), "not valid YAML");
  expect_error(write(dir, "g.yaml", "localizer: {}\n"), "missing section 'descriptor'");
  expect_error(dir.file("nope.yaml"), "cannot open");
  expect_error(write(dir, "h.yaml",
                     "descriptor:\n  method: ldb\n  channels: [grey]\n  group: 1\n"
                     "  ldb_bits: missing_selection.yaml\n"),
               "missing_selection.yaml");
}

TEST(DescriptorConfig, SelectionFilesRoundTripAndAreChecked) {
  test::TempDir dir;
  const LdbSelection sel = make_ldb_selection("mine", {5, 1, 1385, 700});
  const std::string p = dir.file("sel.yaml");
  write_ldb_selection(p, sel);
  EXPECT_EQ(read_ldb_selection(p), sel);
  // No temporary file is left beside it.
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
  // A config can point at it, relative to the config's own folder.
  const auto cfg = write(dir, "cfg.yaml",
                         "descriptor:\n  method: ldb\n  channels: [grey]\n"
                         "  group: 1\n  ldb_bits: sel.yaml\n");
  EXPECT_EQ(load_descriptor_config(cfg).ldb_selection, sel);
  auto bad = [&](const std::string& text, const std::string& needle) {
    const auto f = write(dir, "bad.yaml", text);
    try {
      read_ldb_selection(f);
      FAIL() << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  bad("name: x\nbits: [1, 2, 1386]\n", "out of range");
  bad("name: x\nbits: [1, 2, 2]\n", "listed twice");
  bad("name: x\nbits: [1, a]\n", "not a whole number");
  bad("bits: [1]\n", "missing key 'name'");
  bad("name: x\nbits: [1]\nextra: 2\n", "unknown key 'extra'");
}

}  // namespace
}  // namespace seqloc
