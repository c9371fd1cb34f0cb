// Tests of io/text_descriptors: the one-file-per-image text descriptors and the
// "rows cols" text matrices of the lazy-graph matching tools.
#include "io/text_descriptors.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include "io/error.hpp"
#include "io/image_list.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

void expect_error(const std::function<void()>& fn, const std::string& path,
                  std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no seqloc::Error thrown for " << path;
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << "message does not start with the path: " << msg;
    for (const auto& part : parts) EXPECT_THAT(msg, HasSubstr(part));
  }
}

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = (fs::temp_directory_path() / ("seqloc_text_" + std::to_string(::getpid()) + "_" +
                                          info->test_suite_name() + "_" + info->name()))
                .string();
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }
  std::size_t count() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(path_), {}));
  }

 private:
  std::string path_;
};

// Writes a descriptor file whose values encode (file id, index).
std::string write_descriptor(const TempDir& dir, const std::string& name, float id, std::size_t n,
                             std::size_t h, std::size_t w) {
  std::vector<float> v(n * h * w);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = id * 1000.0f + static_cast<float>(i);
  const std::string path = dir.file(name);
  write_text_descriptor(path, v.data(), n, h, w);
  return path;
}

// --- one descriptor file ----------------------------------------------------------------

TEST(textDescriptor, ReadsHeaderAndValuesInFileOrder) {
  TempDir dir;
  // Number spellings as C++ streams, OverFeat and Python write them.
  write_text(dir.file("a.txt"), "2 1 3\n0 1.5 -2e-3 +3 7.25e+01 0.0244772 \n");
  const auto d = read_text_descriptor(dir.file("a.txt"));
  EXPECT_EQ(d.maps, 2u);
  EXPECT_EQ(d.rows, 1u);
  EXPECT_EQ(d.cols, 3u);
  EXPECT_EQ(d.values, (std::vector<float>{0.0f, 1.5f, -2e-3f, 3.0f, 72.5f, 0.0244772f}));
}

TEST(textDescriptor, ToleratesCrLfAndValuesOverSeveralLines) {
  TempDir dir;
  write_text(dir.file("a.txt"), "1 2 2\r\n1 2\r\n3\t4\r\n\r\n");
  EXPECT_EQ(read_text_descriptor(dir.file("a.txt")).values,
            (std::vector<float>{1.0f, 2.0f, 3.0f, 4.0f}));
}

TEST(textDescriptor, RoundTripIsExact) {
  TempDir dir;
  const std::vector<float> v = {0.0f,
                                -0.0f,
                                1.0f / 3.0f,
                                -123456.789f,
                                std::numeric_limits<float>::max(),
                                std::numeric_limits<float>::min(),
                                std::numeric_limits<float>::denorm_min(),
                                1e-20f,
                                42.0f,
                                -7.5e10f,
                                0.1f,
                                2.5f};
  write_text_descriptor(dir.file("r.txt"), v.data(), 3, 2, 2);
  const auto d = read_text_descriptor(dir.file("r.txt"));
  EXPECT_EQ(d.maps, 3u);
  EXPECT_EQ(d.rows, 2u);
  EXPECT_EQ(d.cols, 2u);
  ASSERT_EQ(d.values.size(), v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    EXPECT_EQ(d.values[i], v[i]) << i;
    EXPECT_EQ(std::signbit(d.values[i]), std::signbit(v[i])) << i;
  }
}

TEST(textDescriptor, OverFeatSizedFile) {
  TempDir dir;
  const std::string path = write_descriptor(dir, "img-feature.txt", 1.0f, 512, 18, 24);
  const auto d = read_text_descriptor(path);
  ASSERT_EQ(d.values.size(), 512u * 18 * 24);
  EXPECT_EQ(d.values[12345], 1000.0f + 12345.0f);
}

TEST(textDescriptor, MissingHeader) {
  TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "missing header: the file is empty"},
      {"\n1 2 3\n", "missing header"},
      {"0.5 1.5 2.5 3.5\n", "missing header"},
      {"3 4\n1 2 3 4 5 6 7 8 9 10 11 12\n", "missing header"},
      {"1 2 3 4\n", "missing header"},
      {"2 x 3\n1 2 3 4 5 6\n", "'x' is not a non-negative integer"},
      {"1.5 2 3\n1\n", "'1.5' is not a non-negative integer"},
      {"-1 2 3\n1\n", "'-1' is not a non-negative integer"},
      {"0 18 24\n", "zero dimension"},
  };
  int i = 0;
  for (const auto& [text, problem] : cases) {
    SCOPED_TRACE(text);
    const std::string path = dir.file("h" + std::to_string(i++) + ".txt");
    write_text(path, text);
    expect_error([&] { read_text_descriptor(path); }, path, {problem});
  }
}

TEST(textDescriptor, NonNumberNamesLineAndValue) {
  TempDir dir;
  write_text(dir.file("a.txt"), "1 1 4\n1 2\n3 abc\n");
  expect_error([&] { read_text_descriptor(dir.file("a.txt")); }, dir.file("a.txt"),
               {"line 3, value 3", "'abc' is not a number"});
  write_text(dir.file("b.txt"), "1 1 2\n1 2,5\n");
  expect_error([&] { read_text_descriptor(dir.file("b.txt")); }, dir.file("b.txt"),
               {"'2,5' is not a number"});
}

TEST(textDescriptor, CountMismatch) {
  TempDir dir;
  write_text(dir.file("few.txt"), "1 1 3\n1 2\n");
  expect_error([&] { read_text_descriptor(dir.file("few.txt")); }, dir.file("few.txt"),
               {"value count mismatch", "1 x 1 x 3 = 3 values, the file has 2"});
  write_text(dir.file("many.txt"), "1 1 3\n1 2 3 4\n");
  expect_error([&] { read_text_descriptor(dir.file("many.txt")); }, dir.file("many.txt"),
               {"value count mismatch", "3 values, the file has 4"});
}

TEST(textDescriptor, NanInfAndOutOfRange) {
  TempDir dir;
  write_text(dir.file("nan.txt"), "1 1 3\n1 nan 3\n");
  expect_error([&] { read_text_descriptor(dir.file("nan.txt")); }, dir.file("nan.txt"),
               {"line 2, value 1", "NaN"});
  write_text(dir.file("inf.txt"), "1 1 3\n1 2 -inf\n");
  expect_error([&] { read_text_descriptor(dir.file("inf.txt")); }, dir.file("inf.txt"),
               {"value 2", "infinite"});
  write_text(dir.file("big.txt"), "1 1 1\n1e39\n");
  expect_error([&] { read_text_descriptor(dir.file("big.txt")); }, dir.file("big.txt"),
               {"'1e39' is out of float32 range"});
}

TEST(textDescriptor, MissingFileAndFolderPath) {
  TempDir dir;
  expect_error([&] { read_text_descriptor(dir.file("none.txt")); }, dir.file("none.txt"),
               {"cannot open"});
  expect_error([&] { read_text_descriptor(dir.path()); }, dir.path(), {"not a regular file"});
}

// --- many files -------------------------------------------------------------------------

TEST(textDescriptor, NaturalLess) {
  EXPECT_TRUE(natural_less("img2", "img10"));
  EXPECT_FALSE(natural_less("img10", "img2"));
  EXPECT_TRUE(natural_less("image_9-feature.txt", "image_10-feature.txt"));
  EXPECT_TRUE(natural_less("a", "a1"));
  EXPECT_TRUE(natural_less("a10", "b"));
  EXPECT_TRUE(natural_less("x1y2", "x1y10"));
  EXPECT_FALSE(natural_less("same", "same"));
}

TEST(textDescriptor, FolderInNaturalOrderSkippingOtherEntries) {
  TempDir dir;
  for (int i : {10, 2, 0, 1, 11}) {
    write_descriptor(dir, "image_" + std::to_string(i) + "-feature.txt", static_cast<float>(i), 2,
                     1, 3);
  }
  write_text(dir.file(".hidden.txt"), "garbage");
  write_text(dir.file("notes.md"), "garbage");
  fs::create_directories(dir.file("folder.txt"));
  const auto files = list_text_descriptor_files(dir.path());
  ASSERT_EQ(files.size(), 5u);
  const std::vector<int> order = {0, 1, 2, 10, 11};
  for (std::size_t i = 0; i < files.size(); ++i)
    EXPECT_EQ(files[i], dir.file("image_" + std::to_string(order[i]) + "-feature.txt"));

  const auto m = read_text_descriptor_folder(dir.path());
  ASSERT_FALSE(m.is_binary());
  ASSERT_EQ(m.rows(), 5u);
  ASSERT_EQ(m.dims(), 6u);
  for (std::size_t r = 0; r < 5; ++r)
    for (std::size_t c = 0; c < 6; ++c)
      EXPECT_EQ(m.vec(r)[c], static_cast<float>(order[r]) * 1000.0f + static_cast<float>(c));

  EXPECT_EQ(list_text_descriptor_files(dir.path(), "").size(), 6u);  // + notes.md
  EXPECT_EQ(list_text_descriptor_files(dir.path(), ".md").size(), 1u);
}

TEST(textDescriptor, ListOfFilesKeepsTheGivenOrder) {
  TempDir dir;
  const auto a = write_descriptor(dir, "a.txt", 1.0f, 1, 1, 4);
  const auto b = write_descriptor(dir, "b.txt", 2.0f, 1, 2, 2);  // same count, other shape
  const auto m = read_text_descriptors({b, a, b});
  ASSERT_EQ(m.rows(), 3u);
  EXPECT_EQ(m.vec(0)[0], 2000.0f);
  EXPECT_EQ(m.vec(1)[3], 1003.0f);
  EXPECT_EQ(m.vec(2)[1], 2001.0f);
}

TEST(textDescriptor, DimensionMismatchNamesTheFile) {
  TempDir dir;
  write_descriptor(dir, "f1.txt", 1.0f, 2, 2, 2);
  write_descriptor(dir, "f2.txt", 2.0f, 2, 2, 2);
  write_descriptor(dir, "f3.txt", 3.0f, 2, 2, 3);
  expect_error([&] { read_text_descriptor_folder(dir.path()); }, dir.file("f3.txt"),
               {"has 12 values (header '2 2 3')", dir.file("f1.txt") + " has 8", "same dimension"});
}

TEST(textDescriptor, ErrorInOneFileNamesThatFile) {
  TempDir dir;
  write_descriptor(dir, "f1.txt", 1.0f, 1, 1, 2);
  write_text(dir.file("f2.txt"), "1 1 2\n1 oops\n");
  expect_error([&] { read_text_descriptor_folder(dir.path()); }, dir.file("f2.txt"),
               {"'oops' is not a number"});
}

TEST(textDescriptor, EmptyOrMissingFolder) {
  TempDir dir;
  write_text(dir.file("other.dat"), "1 1 1\n1\n");
  expect_error([&] { read_text_descriptor_folder(dir.path()); }, dir.path(),
               {"no descriptor files (*.txt)"});
  expect_error([&] { read_text_descriptor_folder(dir.file("nope")); }, dir.file("nope"),
               {"not a folder"});
  EXPECT_THROW(read_text_descriptors({}), Error);
}

TEST(textDescriptor, FailedWriteLeavesNothing) {
  TempDir dir;
  const float v[2] = {1.0f, 2.0f};
  const std::string path = dir.file("missing/d.txt");
  expect_error([&] { write_text_descriptor(path, v, 1, 1, 2); }, path,
               {"cannot create a temporary file"});
  fs::create_directories(dir.file("d.txt/x"));
  expect_error([&] { write_text_descriptor(dir.file("d.txt"), v, 1, 1, 2); }, dir.file("d.txt"),
               {"cannot rename"});
  EXPECT_EQ(dir.count(), 1u);
  expect_error([&] { write_text_descriptor(dir.file("z.txt"), v, 0, 1, 2); }, dir.file("z.txt"),
               {"zero dimension"});
  EXPECT_EQ(dir.count(), 1u);
}

// --- text matrices ----------------------------------------------------------------------

TEST(textMatrix, RoundTripIsExact) {
  TempDir dir;
  std::vector<float> v(3 * 5);
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = static_cast<float>(std::cos(static_cast<double>(i) * 0.7) / 3.0);
  write_text_matrix(dir.file("m.txt"), v.data(), 3, 5);
  const auto m = read_text_matrix(dir.file("m.txt"));
  EXPECT_EQ(m.rows, 3u);
  EXPECT_EQ(m.cols, 5u);
  EXPECT_EQ(m.values, v);
  std::ifstream in(dir.file("m.txt"));
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first, "3 5");
}

TEST(textMatrix, ReadsTheToolsLayout) {
  TempDir dir;
  // The layout of a similarity matrix written by the tools: header, one row per line,
  // a space after every value.
  write_text(dir.file("cost.txt"),
             "3 5\n0.2 0.8 0.14 0.9 0.8 \n0.9 0.8 0.5 0.25 0.7 \n0.9 0.05 0.4 0.4 0.2 \n");
  const auto m = read_text_matrix(dir.file("cost.txt"));
  ASSERT_EQ(m.rows, 3u);
  ASSERT_EQ(m.cols, 5u);
  EXPECT_EQ(m.at(0, 2), 0.14f);
  EXPECT_EQ(m.at(1, 3), 0.25f);
  EXPECT_EQ(m.at(2, 1), 0.05f);
}

TEST(textMatrix, HeaderlessVariant) {
  TempDir dir;
  write_text(dir.file("m.txt"), "0.2 0.8 0.14\n0.9 0.8 0.5\n");
  const auto m = read_text_matrix_no_header(dir.file("m.txt"), 2, 3);
  EXPECT_EQ(m.at(1, 2), 0.5f);
  expect_error([&] { read_text_matrix_no_header(dir.file("m.txt"), 3, 3); }, dir.file("m.txt"),
               {"value count mismatch", "3 x 3 (given) = 9 values, the file has 6"});
}

TEST(textMatrix, Errors) {
  TempDir dir;
  write_text(dir.file("nohdr.txt"), "0.2 0.8 0.14\n0.9 0.8 0.5\n");
  expect_error([&] { read_text_matrix(dir.file("nohdr.txt")); }, dir.file("nohdr.txt"),
               {"missing header", "'rows cols'"});
  write_text(dir.file("count.txt"), "3 5\n1 2 3 4 5\n1 2 3 4 5\n1 2 3 4\n");
  expect_error([&] { read_text_matrix(dir.file("count.txt")); }, dir.file("count.txt"),
               {"value count mismatch", "3 x 5 = 15 values, the file has 14"});
  write_text(dir.file("nan.txt"), "2 3\n1 2 3\n4 5 nan\n");
  expect_error([&] { read_text_matrix(dir.file("nan.txt")); }, dir.file("nan.txt"),
               {"line 3, row 1, column 2", "NaN"});
  write_text(dir.file("word.txt"), "2 2\n1 2\nx 4\n");
  expect_error([&] { read_text_matrix(dir.file("word.txt")); }, dir.file("word.txt"),
               {"row 1, column 0", "'x' is not a number"});
  write_text(dir.file("inf.txt"), "1 2\n1 inf\n");
  expect_error([&] { read_text_matrix(dir.file("inf.txt")); }, dir.file("inf.txt"),
               {"row 0, column 1", "infinite"});
  EXPECT_EQ(read_text_matrix(dir.file("inf.txt"), true).at(0, 1),
            std::numeric_limits<float>::infinity());
  write_text(dir.file("nan2.txt"), "1 1\nnan\n");
  expect_error([&] { read_text_matrix(dir.file("nan2.txt"), true); }, dir.file("nan2.txt"),
               {"NaN"});
  const float v[1] = {1.0f};
  expect_error([&] { write_text_matrix(dir.file("none/m.txt"), v, 1, 1); }, dir.file("none/m.txt"),
               {"cannot create a temporary file"});
  expect_error([&] { write_text_matrix(dir.file("e.txt"), v, 0, 1); }, dir.file("e.txt"),
               {"zero dimension"});
}

}  // namespace
}  // namespace seqloc
