// Tests of io/npy: reading files written by NumPy (tests/fixtures/make_fixtures.py,
// whose formulas are repeated here), refusing bad input with a message naming the file
// and the problem, atomic writing, and memory mapping.
#include "io/npy.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/checksum.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// --- the formulas of make_fixtures.py --------------------------------------------------

constexpr std::size_t kN = 5, kD = 7;
float float_value(std::size_t r, std::size_t c) {
  return static_cast<float>(static_cast<double>(r * kD + c) * 0.125 - 1.0);
}
float tenth_value(std::size_t r, std::size_t c) {
  return static_cast<float>(static_cast<double>(r * kD + c) * 0.1 - 1.0);
}
std::uint8_t byte_value(std::size_t r, std::size_t j) {
  return static_cast<std::uint8_t>((r * 31 + j * 17 + 5) % 256);
}
std::uint64_t word_value(std::uint64_t r, std::uint64_t i) {
  return r * 0x9E3779B97F4A7C15ull + i * 0x0123456789ABCDEFull + 0x1111;
}

// --- helpers ----------------------------------------------------------------------------

std::string fixture(const std::string& name) {
  return std::string(SEQLOC_FIXTURE_DIR) + "/" + name;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A version 1.0 .npy file with a header dict written by hand.
std::string npy_bytes(const std::string& dict, const std::string& data = "") {
  std::string text = dict;
  text.append((64 - (10 + text.size() + 1) % 64) % 64, ' ');
  text += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(text.size() & 0xFF);
  out += static_cast<char>(text.size() >> 8);
  return out + text + data;
}

// `fn` must throw seqloc::Error "<path>: ..." whose message holds every part.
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

void expect_read_error(const std::string& path, std::initializer_list<std::string> parts,
                       const NpyReadOptions& opts = {}) {
  expect_error([&] { read_npy_descriptors(path, opts); }, path, parts);
}

// A fresh folder per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = (fs::temp_directory_path() / ("seqloc_npy_" + std::to_string(::getpid()) + "_" +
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
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_))
      names.push_back(e.path().filename().string());
    return names;
  }

 private:
  std::string path_;
};

void expect_float_formula(const DescriptorMatrix& m) {
  ASSERT_FALSE(m.is_binary());
  ASSERT_EQ(m.rows(), kN);
  ASSERT_EQ(m.dims(), kD);
  for (std::size_t r = 0; r < kN; ++r)
    for (std::size_t c = 0; c < kD; ++c) EXPECT_EQ(m.vec(r)[c], float_value(r, c)) << r << "," << c;
}

std::uint32_t float_bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

// --- header -----------------------------------------------------------------------------

TEST(npyHeader, Version1Fields) {
  const auto h = read_npy_header(fixture("f32_le_v1.npy"));
  EXPECT_EQ(h.major, 1);
  EXPECT_EQ(h.minor, 0);
  EXPECT_EQ(h.descr, "<f4");
  EXPECT_FALSE(h.fortran_order);
  EXPECT_EQ(h.shape, (std::vector<std::size_t>{kN, kD}));
  EXPECT_EQ(h.data_offset % 64, 0u);
  EXPECT_EQ(h.file_size, h.data_offset + kN * kD * 4);
}

TEST(npyHeader, Versions2And3) {
  for (int v : {2, 3}) {
    const auto h = read_npy_header(fixture("f32_le_v" + std::to_string(v) + ".npy"));
    EXPECT_EQ(h.major, v);
    EXPECT_EQ(h.descr, "<f4");
    EXPECT_EQ(h.shape, (std::vector<std::size_t>{kN, kD}));
    EXPECT_EQ(h.data_offset % 64, 0u);
  }
}

TEST(npyHeader, FortranOrderAndStructuredDescr) {
  EXPECT_TRUE(read_npy_header(fixture("f32_fortran.npy")).fortran_order);
  const auto h = read_npy_header(fixture("structured.npy"));
  EXPECT_EQ(h.descr.front(), '[');
  EXPECT_EQ(h.shape, (std::vector<std::size_t>{3}));
  EXPECT_TRUE(read_npy_header(fixture("scalar.npy")).shape.empty());
}

// --- reading float descriptors ----------------------------------------------------------

TEST(npyRead, Float32EveryVersionAndByteOrder) {
  for (const char* name : {"f32_le_v1.npy", "f32_le_v2.npy", "f32_le_v3.npy", "f32_be_v1.npy",
                           "f32_be_v2.npy", "f32_native.npy"}) {
    SCOPED_TRACE(name);
    expect_float_formula(read_npy_descriptors(fixture(name)));
  }
}

TEST(npyRead, Float16BothByteOrders) {
  expect_float_formula(read_npy_descriptors(fixture("f16_le.npy")));
  expect_float_formula(read_npy_descriptors(fixture("f16_be.npy")));
}

TEST(npyRead, Float64BothByteOrders) {
  expect_float_formula(read_npy_descriptors(fixture("f64_le.npy")));
  expect_float_formula(read_npy_descriptors(fixture("f64_be.npy")));
}

TEST(npyRead, Float64RoundsToNearestFloat32) {
  const auto m = read_npy_descriptors(fixture("f64_tenth.npy"));
  for (std::size_t r = 0; r < kN; ++r)
    for (std::size_t c = 0; c < kD; ++c) EXPECT_EQ(m.vec(r)[c], tenth_value(r, c));
}

TEST(npyRead, OneDimensionalArrayIsOneRow) {
  const auto m = read_npy_descriptors(fixture("f32_vec.npy"));
  ASSERT_EQ(m.rows(), 1u);
  ASSERT_EQ(m.dims(), kD);
  for (std::size_t c = 0; c < kD; ++c) EXPECT_EQ(m.vec(0)[c], float_value(0, c));
}

TEST(npyRead, Float16SpecialValues) {
  const auto m = read_npy_descriptors(fixture("f16_special.npy"));
  ASSERT_EQ(m.rows(), 1u);
  ASSERT_EQ(m.dims(), 10u);
  const float* v = m.vec(0);
  EXPECT_EQ(float_bits(v[0]), 0u);            // +0
  EXPECT_EQ(float_bits(v[1]), 0x80000000u);   // -0
  EXPECT_EQ(v[2], std::ldexp(1.0f, -24));     // smallest subnormal
  EXPECT_EQ(v[3], std::ldexp(1023.0f, -24));  // largest subnormal
  EXPECT_EQ(v[4], std::ldexp(1.0f, -14));     // smallest normal
  EXPECT_EQ(v[5], 1.0f);
  EXPECT_EQ(v[6], -2.0f);
  EXPECT_EQ(v[7], 65504.0f);                                 // largest finite
  EXPECT_EQ(v[8], std::ldexp(1.0f + 341.0f / 1024.0f, -2));  // 0x3555 ~ 1/3
  EXPECT_EQ(v[9], -std::ldexp(1.0f, -24));
}

TEST(npyRead, HalfToFloatMatchesNumpyForEveryPattern) {
  const std::string table = read_bytes(fixture("f16_all_as_f32.bin"));
  ASSERT_EQ(table.size(), 65536u * 4);
  for (std::uint32_t h = 0; h < 65536; ++h) {
    float want;
    std::memcpy(&want, table.data() + 4 * h, 4);
    const float got = half_to_float(static_cast<std::uint16_t>(h));
    if (std::isnan(want))
      EXPECT_TRUE(std::isnan(got)) << std::hex << h;
    else
      EXPECT_EQ(float_bits(got), float_bits(want)) << std::hex << h;
  }
  EXPECT_EQ(half_to_float(0x7C00), std::numeric_limits<float>::infinity());
  EXPECT_EQ(half_to_float(0xFC00), -std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(half_to_float(0x7E00)));
  EXPECT_TRUE(std::isnan(half_to_float(0xFC01)));
}

// --- reading binary codes ---------------------------------------------------------------

TEST(npyRead, Uint8CodesBitOrder) {
  const auto m = read_npy_descriptors(fixture("u8_codes32.npy"));
  ASSERT_TRUE(m.is_binary());
  ASSERT_EQ(m.rows(), 6u);
  ASSERT_EQ(m.dims(), 256u);
  for (std::size_t r = 0; r < 6; ++r)
    for (std::size_t k = 0; k < 256; ++k)
      ASSERT_EQ(m.bit(r, k), ((byte_value(r, k / 8) >> (k % 8)) & 1) != 0) << r << "," << k;
}

TEST(npyRead, Uint8CodesShorterThanAWord) {
  const auto m = read_npy_descriptors(fixture("u8_codes4.npy"));
  ASSERT_EQ(m.dims(), 32u);
  ASSERT_EQ(m.words_per_row(), 1u);
  for (std::size_t r = 0; r < 6; ++r) {
    std::uint64_t want = 0;
    for (std::size_t j = 0; j < 4; ++j) want |= std::uint64_t{byte_value(r, j)} << (8 * j);
    EXPECT_EQ(m.code(r)[0], want);
  }
}

TEST(npyRead, Uint8CodesWithExplicitBitCount) {
  NpyReadOptions opts;
  opts.bits = 100;
  const auto m = read_npy_descriptors(fixture("u8_codes100.npy"), opts);
  ASSERT_EQ(m.dims(), 100u);
  ASSERT_EQ(m.words_per_row(), 2u);
  for (std::size_t r = 0; r < 6; ++r) {
    for (std::size_t k = 0; k < 100; ++k)
      ASSERT_EQ(m.bit(r, k), ((byte_value(r, k / 8) >> (k % 8)) & 1) != 0);
    EXPECT_EQ(m.code(r)[1] >> 36, 0u);
  }
}

TEST(npyRead, Uint8CodeVectorIsOneRow) {
  const auto m = read_npy_descriptors(fixture("u8_codes_vec.npy"));
  ASSERT_EQ(m.rows(), 1u);
  ASSERT_EQ(m.dims(), 64u);
  for (std::size_t k = 0; k < 64; ++k)
    EXPECT_EQ(m.bit(0, k), ((byte_value(0, k / 8) >> (k % 8)) & 1) != 0);
}

TEST(npyRead, Uint64CodesBothByteOrders) {
  for (const char* name : {"u64_le.npy", "u64_be.npy"}) {
    SCOPED_TRACE(name);
    const auto m = read_npy_descriptors(fixture(name));
    ASSERT_TRUE(m.is_binary());
    ASSERT_EQ(m.rows(), 4u);
    ASSERT_EQ(m.dims(), 128u);
    for (std::size_t r = 0; r < 4; ++r)
      for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(m.code(r)[i], word_value(r, i));
  }
}

TEST(npyRead, BitCountLargerThanTheRowIsRefused) {
  NpyReadOptions opts;
  opts.bits = 257;
  expect_read_error(fixture("u8_codes32.npy"), {"257 bits", "exceeds the 256 bits"}, opts);
}

TEST(npyRead, NonzeroBitsBeyondTheBitCountAreRefused) {
  NpyReadOptions opts;
  opts.bits = 100;
  expect_read_error(fixture("u8_codes32.npy"), {"row 0", "nonzero bits at or beyond bit 100"},
                    opts);
  opts.bits = 100;
  expect_read_error(fixture("u64_le.npy"), {"nonzero bits at or beyond bit 100", "word 1"}, opts);
  opts.memory_map = true;
  expect_read_error(fixture("u8_codes32.npy"), {"nonzero bits at or beyond bit 100"}, opts);
}

// --- memory mapping ---------------------------------------------------------------------

TEST(npyMmap, MappedFloatsEqualTheCopy) {
  NpyReadOptions opts;
  opts.memory_map = true;
  for (const char* name : {"f32_le_v1.npy", "f32_le_v2.npy", "f32_le_v3.npy", "f32_vec.npy"}) {
    SCOPED_TRACE(name);
    const auto copied = read_npy_descriptors(fixture(name));
    const auto mapped = read_npy_descriptors(fixture(name), opts);
    EXPECT_FALSE(is_memory_mapped(copied));
    EXPECT_TRUE(is_memory_mapped(mapped));
    EXPECT_TRUE(same_contents(copied, mapped));
  }
}

TEST(npyMmap, MappedCodesEqualTheCopy) {
  NpyReadOptions opts;
  opts.memory_map = true;
  for (const char* name : {"u8_codes32.npy", "u64_le.npy", "u8_codes_vec.npy"}) {
    SCOPED_TRACE(name);
    const auto mapped = read_npy_descriptors(fixture(name), opts);
    EXPECT_TRUE(is_memory_mapped(mapped));
    EXPECT_TRUE(same_contents(read_npy_descriptors(fixture(name)), mapped));
  }
  opts.bits = 100;
  const auto mapped = read_npy_descriptors(fixture("u8_codes100.npy"), opts);
  EXPECT_TRUE(is_memory_mapped(mapped));
  NpyReadOptions copy_opts;
  copy_opts.bits = 100;
  EXPECT_TRUE(same_contents(read_npy_descriptors(fixture("u8_codes100.npy"), copy_opts), mapped));
}

TEST(npyMmap, UnmappableLayoutsFallBackToACopy) {
  NpyReadOptions opts;
  opts.memory_map = true;
  for (const char* name :
       {"f32_be_v1.npy", "f16_le.npy", "f64_le.npy", "u8_codes4.npy", "u64_be.npy"}) {
    SCOPED_TRACE(name);
    const auto m = read_npy_descriptors(fixture(name), opts);
    EXPECT_FALSE(is_memory_mapped(m));
    EXPECT_TRUE(same_contents(read_npy_descriptors(fixture(name)), m));
  }
}

TEST(npyMmap, MappedReadStillValidates) {
  NpyReadOptions opts;
  opts.memory_map = true;
  expect_read_error(fixture("f32_nan.npy"), {"nan at row 2, column 3"}, opts);
}

// --- the file's checksum, checked by the reader (NpyReadOptions::crc32) -----------------

TEST(npyChecksum, MappedAndCopiedReadsCheckTheWholeFilesCrc) {
  for (bool map : {false, true})
    for (const char* name : {"f32_le_v1.npy", "f32_be_v1.npy", "f16_le.npy", "u8_codes32.npy",
                             "u64_le.npy", "u64_be.npy", "f64_le.npy"}) {
      SCOPED_TRACE(std::string(name) + (map ? " mapped" : " copied"));
      NpyReadOptions opts;
      opts.memory_map = map;
      opts.keep_float16 = true;
      const auto plain = read_npy_descriptors(fixture(name), opts);
      const std::uint32_t crc = file_crc32(fixture(name));
      opts.crc32 = crc;
      EXPECT_TRUE(same_contents(read_npy_descriptors(fixture(name), opts), plain));
      opts.crc32 = crc ^ 1u;
      opts.crc32_origin = "the manifest says";
      expect_read_error(fixture(name),
                        {"checksum mismatch: CRC32 " + hex32(crc) + ", the manifest says " +
                         hex32(crc ^ 1u) + " (the file is corrupt or was changed)"},
                        opts);
    }
}

TEST(npyChecksum, AFileOfManyPiecesIsCheckedAsOneAndABadValueIsFoundWhereItIs) {
  // 5000 x 1024 float32 (20 MB): the mapped check runs in pieces of about 8 MB on every core.
  TempDir dir;
  const std::string path = dir.file("big.npy");
  auto m = DescriptorMatrix::floats(5000, 1024);
  for (std::size_t r = 0; r < m.rows(); ++r)
    for (std::size_t c = 0; c < 1024; ++c)
      m.mutable_vec(r)[c] = static_cast<float>((r * 1024 + c) % 977) * 0.01f;
  write_npy(path, m);
  NpyReadOptions opts;
  opts.memory_map = true;
  opts.crc32 = file_crc32(path);
  const auto got = read_npy_descriptors(path, opts);
  EXPECT_TRUE(is_memory_mapped(got));
  EXPECT_TRUE(same_contents(got, m));

  std::string bytes = read_bytes(path);
  const std::size_t header = bytes.size() - 5000 * 1024 * 4;
  // One finite value changed in the middle of the file: only the checksum can tell.
  std::string changed = bytes;
  changed[header + (2600 * 1024 + 5) * 4] ^= 0x01;
  write_bytes(path, changed);
  expect_read_error(path, {"checksum mismatch"}, opts);
  // A NaN at row 4000 with the file's own checksum: the value is named.
  std::string nan = bytes;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan[header + (4000 * 1024 + 7) * 4], &q, 4);
  write_bytes(path, nan);
  opts.crc32 = file_crc32(path);
  expect_read_error(path, {"non-finite value nan at row 4000, column 7"}, opts);
  // The same NaN against the old checksum: the file is corrupt, first of all.
  opts.crc32 = file_crc32(path) ^ 0x80u;
  expect_read_error(path, {"checksum mismatch"}, opts);
}

TEST(npyMmap, MappingOutlivesTheFileNameAndMoves) {
  TempDir dir;
  const std::string path = dir.file("copy.npy");
  fs::copy_file(fixture("f32_le_v1.npy"), path);
  NpyReadOptions opts;
  opts.memory_map = true;
  auto mapped = read_npy_descriptors(path, opts);
  fs::remove(path);  // the mapping keeps the data
  DescriptorMatrix moved = std::move(mapped);
  EXPECT_TRUE(is_memory_mapped(moved));
  expect_float_formula(moved);
}

// --- bad input --------------------------------------------------------------------------

TEST(npyErrors, BadMagic) {
  TempDir dir;
  std::string bytes = read_bytes(fixture("f32_le_v1.npy"));
  bytes[1] = 'X';
  write_bytes(dir.file("magic.npy"), bytes);
  expect_read_error(dir.file("magic.npy"), {"not a .npy file", "bad magic"});
  write_bytes(dir.file("empty.npy"), "");
  expect_read_error(dir.file("empty.npy"), {"not a .npy file"});
  write_bytes(dir.file("text.npy"), "1 2 3\n");
  expect_error([&] { read_npy_header(dir.file("text.npy")); }, dir.file("text.npy"), {"bad magic"});
}

TEST(npyErrors, UnsupportedVersion) {
  TempDir dir;
  std::string bytes = read_bytes(fixture("f32_le_v1.npy"));
  bytes[6] = 4;
  write_bytes(dir.file("v4.npy"), bytes);
  expect_read_error(dir.file("v4.npy"), {"unsupported .npy format version 4.0"});
  bytes[6] = 1;
  bytes[7] = 1;
  write_bytes(dir.file("v11.npy"), bytes);
  expect_read_error(dir.file("v11.npy"), {"unsupported .npy format version 1.1"});
}

TEST(npyErrors, MalformedHeaderDicts) {
  TempDir dir;
  const std::string ok_data(kN * kD * 4, '\0');
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{'descr': '<f4', 'fortran_order': False}", "missing key 'shape'"},
      {"{'fortran_order': False, 'shape': (5, 7)}", "missing key 'descr'"},
      {"{'descr': '<f4', 'fortran_order': False, 'shape': (5, 7), 'extra': 1}",
       "unknown key 'extra'"},
      {"{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (5, 7)}",
       "duplicate key 'descr'"},
      {"{'descr': '<f4', 'fortran_order': 0, 'shape': (5, 7)}", "True or False"},
      {"{'descr': '<f4', 'fortran_order': False, 'shape': [5, 7]}", "tuple of integers"},
      {"{'descr': '<f4', 'fortran_order': False, 'shape': (5, -7)}", "non-negative integers"},
      {"{'descr': '<f4', 'fortran_order': False, 'shape': (35)}", "1-tuple"},
      {"{'descr': '<f4', 'fortran_order': False, 'shape': (5, 7), } junk", "after the closing"},
      {"'descr': '<f4', 'fortran_order': False, 'shape': (5, 7)", "must start with '{'"},
      {"{'descr': '<f4", "unterminated string"},
      {"{descr: '<f4', 'fortran_order': False, 'shape': (5, 7)}", "quoted key"},
      {"{'descr' '<f4', 'fortran_order': False, 'shape': (5, 7)}", "expected ':'"},
      {"{'descr': 4, 'fortran_order': False, 'shape': (5, 7)}", "string or a list"},
      {"", "must start with '{'"},
  };
  int i = 0;
  for (const auto& [dict, problem] : cases) {
    SCOPED_TRACE(dict);
    const std::string path = dir.file("bad" + std::to_string(i++) + ".npy");
    write_bytes(path, npy_bytes(dict, ok_data));
    expect_read_error(path, {"malformed .npy header", problem});
  }
}

TEST(npyErrors, TruncatedHeader) {
  TempDir dir;
  write_bytes(dir.file("short.npy"), read_bytes(fixture("f32_le_v1.npy")).substr(0, 40));
  expect_read_error(dir.file("short.npy"), {"truncated .npy header"});
  write_bytes(dir.file("nolen.npy"), read_bytes(fixture("f32_le_v2.npy")).substr(0, 10));
  expect_read_error(dir.file("nolen.npy"), {"truncated .npy header"});
}

TEST(npyErrors, TruncatedData) {
  TempDir dir;
  const std::string bytes = read_bytes(fixture("f32_le_v1.npy"));
  write_bytes(dir.file("cut1.npy"), bytes.substr(0, bytes.size() - 1));
  expect_read_error(dir.file("cut1.npy"),
                    {"truncated data", "(5, 7)", "needs 140 data bytes", "has 139"});
  const auto offset = read_npy_header(fixture("f32_le_v1.npy")).data_offset;
  write_bytes(dir.file("nodata.npy"), bytes.substr(0, offset));
  expect_read_error(dir.file("nodata.npy"), {"truncated data", "has 0"});
  NpyReadOptions opts;
  opts.memory_map = true;
  expect_read_error(dir.file("cut1.npy"), {"truncated data"}, opts);
  const std::string codes = read_bytes(fixture("u8_codes32.npy"));
  write_bytes(dir.file("codes.npy"), codes.substr(0, codes.size() - 32));
  expect_read_error(dir.file("codes.npy"), {"truncated data"});
}

TEST(npyErrors, ExtraTrailingBytes) {
  TempDir dir;
  write_bytes(dir.file("extra.npy"), read_bytes(fixture("f32_le_v3.npy")) + "abc");
  expect_read_error(dir.file("extra.npy"), {"3 extra bytes after the data"});
}

TEST(npyErrors, FortranOrder) {
  expect_read_error(fixture("f32_fortran.npy"), {"Fortran-order", "fortran_order is True"});
}

TEST(npyErrors, ObjectArray) {
  expect_read_error(fixture("object.npy"), {"object arrays", "pickle"});
}

TEST(npyErrors, UnsupportedDtypes) {
  for (const auto& [name, descr] :
       std::vector<std::pair<std::string, std::string>>{{"i32.npy", "'<i4'"},
                                                        {"c64.npy", "'<c8'"},
                                                        {"bool.npy", "'|b1'"},
                                                        {"unicode.npy", "'<U2'"},
                                                        {"structured.npy", "structured array"}}) {
    SCOPED_TRACE(name);
    expect_read_error(fixture(name), {"unsupported dtype", descr});
  }
  TempDir dir;
  write_bytes(dir.file("nobyteorder.npy"),
              npy_bytes("{'descr': '|f4', 'fortran_order': False, 'shape': (5, 7), }",
                        std::string(140, '\0')));
  expect_read_error(dir.file("nobyteorder.npy"), {"'|f4'", "no byte order"});
}

TEST(npyErrors, ZeroDimension) {
  expect_read_error(fixture("zero_rows.npy"), {"shape (0, 4) has a zero dimension"});
  expect_read_error(fixture("zero_cols.npy"), {"shape (3, 0) has a zero dimension"});
}

TEST(npyErrors, WrongNumberOfDimensions) {
  expect_read_error(fixture("scalar.npy"), {"0-d", "expected shape [N, D] or [D]"});
  expect_read_error(fixture("three_d.npy"), {"3-d array of shape (2, 3, 4)"});
}

TEST(npyErrors, NonFiniteFloatsNameRowAndColumn) {
  expect_read_error(fixture("f32_nan.npy"), {"non-finite value nan at row 2, column 3"});
  expect_read_error(fixture("f32_inf.npy"), {"non-finite value inf at row 1, column 2"});
  expect_read_error(fixture("f32_neginf.npy"), {"non-finite value -inf at row 0, column 4"});
  expect_read_error(fixture("f64_inf.npy"), {"non-finite value inf at row 4, column 6"});
  expect_read_error(fixture("f16_nan.npy"), {"non-finite value nan at row 4, column 0"});
  expect_read_error(fixture("f16_inf.npy"), {"non-finite value -inf at row 2, column 5"});
  expect_read_error(fixture("f64_huge.npy"), {"out of float32 range", "at row 3, column 1"});
}

TEST(npyErrors, MissingFileAndFolder) {
  TempDir dir;
  expect_read_error(dir.file("missing.npy"), {"cannot open", "No such file"});
  expect_read_error(dir.path(), {"not a regular file"});
}

// --- writing ----------------------------------------------------------------------------

DescriptorMatrix sample_floats(std::size_t rows, std::size_t dims) {
  auto m = DescriptorMatrix::floats(rows, dims);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < dims; ++c)
      m.mutable_vec(r)[c] =
          static_cast<float>(std::sin(0.37 * static_cast<double>(r * dims + c)) * 1e3);
  return m;
}

DescriptorMatrix sample_codes(std::size_t rows, std::size_t bits) {
  auto m = DescriptorMatrix::binary(rows, bits);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t k = 0; k < bits; ++k) m.set_bit(r, k, (r * 7 + k * 13) % 5 < 2);
  return m;
}

TEST(npyWrite, FloatRoundTrip) {
  TempDir dir;
  const auto m = sample_floats(9, 13);
  write_npy(dir.file("f.npy"), m);
  const auto h = read_npy_header(dir.file("f.npy"));
  EXPECT_EQ(h.major, 1);
  EXPECT_EQ(h.descr, "<f4");
  EXPECT_EQ(h.shape, (std::vector<std::size_t>{9, 13}));
  EXPECT_EQ(h.data_offset % 64, 0u);
  EXPECT_TRUE(same_contents(m, read_npy_descriptors(dir.file("f.npy"))));
  NpyReadOptions opts;
  opts.memory_map = true;
  const auto mapped = read_npy_descriptors(dir.file("f.npy"), opts);
  EXPECT_TRUE(is_memory_mapped(mapped));
  EXPECT_TRUE(same_contents(m, mapped));
}

TEST(npyWrite, BinaryRoundTripWholeWords) {
  TempDir dir;
  const auto m = sample_codes(11, 256);
  write_npy(dir.file("b.npy"), m);
  const auto h = read_npy_header(dir.file("b.npy"));
  EXPECT_EQ(h.descr, "|u1");
  EXPECT_EQ(h.shape, (std::vector<std::size_t>{11, 32}));
  EXPECT_TRUE(same_contents(m, read_npy_descriptors(dir.file("b.npy"))));
}

TEST(npyWrite, BinaryRoundTripBitsNotAMultipleOf64) {
  TempDir dir;
  for (std::size_t bits : {1u, 63u, 65u, 100u, 200u}) {
    SCOPED_TRACE(bits);
    const auto m = sample_codes(7, bits);
    const std::string path = dir.file("b" + std::to_string(bits) + ".npy");
    write_npy(path, m);
    EXPECT_EQ(read_npy_header(path).shape, (std::vector<std::size_t>{7, m.words_per_row() * 8}));
    NpyReadOptions opts;
    opts.bits = bits;
    EXPECT_TRUE(same_contents(m, read_npy_descriptors(path, opts)));
    opts.memory_map = true;
    const auto mapped = read_npy_descriptors(path, opts);
    EXPECT_TRUE(is_memory_mapped(mapped));
    EXPECT_TRUE(same_contents(m, mapped));
    // Without the bit count the padding shows up as zero bits.
    const auto whole = read_npy_descriptors(path);
    EXPECT_EQ(whole.dims(), m.words_per_row() * 64);
    for (std::size_t r = 0; r < 7; ++r)
      for (std::size_t k = 0; k < whole.dims(); ++k)
        ASSERT_EQ(whole.bit(r, k), k < bits && m.bit(r, k));
  }
}

TEST(npyWrite, OverwritesAnExistingFile) {
  TempDir dir;
  write_npy(dir.file("f.npy"), sample_floats(3, 4));
  const auto second = sample_floats(5, 2);
  write_npy(dir.file("f.npy"), second);
  EXPECT_TRUE(same_contents(second, read_npy_descriptors(dir.file("f.npy"))));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"f.npy"});
}

TEST(npyWrite, EmptyMatrixIsRefused) {
  TempDir dir;
  expect_error([&] { write_npy(dir.file("e.npy"), DescriptorMatrix::floats(0, 4)); },
               dir.file("e.npy"), {"no rows"});
  expect_error([&] { write_npy(dir.file("e.npy"), DescriptorMatrix()); }, dir.file("e.npy"),
               {"no rows"});
  EXPECT_TRUE(dir.entries().empty());
}

TEST(npyWrite, FailedWriteIntoAMissingFolderLeavesNothing) {
  TempDir dir;
  const std::string path = dir.file("no/such/folder/f.npy");
  expect_error([&] { write_npy(path, sample_floats(2, 2)); }, path,
               {"cannot create a temporary file", "No such file"});
  EXPECT_TRUE(dir.entries().empty());
}

TEST(npyWrite, FailedRenameRemovesTheTemporaryFile) {
  TempDir dir;
  // The target is a non-empty folder: the data is written, then rename() fails.
  fs::create_directories(dir.file("target.npy/inside"));
  expect_error([&] { write_npy(dir.file("target.npy"), sample_floats(20, 30)); },
               dir.file("target.npy"), {"cannot rename"});
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"target.npy"});
  EXPECT_TRUE(fs::is_directory(dir.file("target.npy/inside")));
}

TEST(npyWrite, AbandonedWriterKeepsTheOldFile) {
  TempDir dir;
  const auto old = sample_floats(3, 3);
  write_npy(dir.file("f.npy"), old);
  {
    AtomicFileWriter w(dir.file("f.npy"));
    w.write("garbage");
    EXPECT_EQ(dir.entries().size(), 2u);  // the old file and the hidden temporary
  }                                       // no commit()
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"f.npy"});
  EXPECT_TRUE(same_contents(old, read_npy_descriptors(dir.file("f.npy"))));
}

TEST(npyWrite, GenericMatrixWriters) {
  TempDir dir;
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 0.0f, 1e-3f, 7.0f};
  write_npy_matrix(dir.file("f.npy"), f.data(), 2, 3);
  const auto mf = read_npy_float_matrix(dir.file("f.npy"));
  EXPECT_EQ(mf.rows, 2u);
  EXPECT_EQ(mf.cols, 3u);
  EXPECT_EQ(mf.values, f);
  EXPECT_EQ(mf.at(1, 2), 7.0f);

  const std::vector<double> d = {0.1, 0.2, 0.3, 0.4};
  write_npy_matrix(dir.file("d.npy"), d.data(), 4, 1);
  EXPECT_EQ(read_npy_header(dir.file("d.npy")).descr, "<f8");
  const auto md = read_npy_float_matrix(dir.file("d.npy"));
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(md.values[i], static_cast<float>(d[i]));

  const std::vector<std::int32_t> ints = {-1, 2, -3, 4};
  write_npy_matrix(dir.file("i.npy"), ints.data(), 2, 2);
  const std::vector<std::uint32_t> uints = {1, 2, 4000000000u};
  write_npy_matrix(dir.file("u.npy"), uints.data(), 1, 3);
  for (const auto& [name, descr] :
       std::vector<std::pair<std::string, std::string>>{{"i.npy", "<i4"}, {"u.npy", "<u4"}}) {
    const auto h = read_npy_header(dir.file(name));
    EXPECT_EQ(h.descr, descr);
    EXPECT_EQ(h.data_offset % 64, 0u);
    const std::string bytes = read_bytes(dir.file(name));
    const void* want = name == "i.npy" ? static_cast<const void*>(ints.data()) : uints.data();
    ASSERT_EQ(bytes.size() - h.data_offset, (name == "i.npy" ? 4u : 3u) * 4);
    EXPECT_EQ(std::memcmp(bytes.data() + h.data_offset, want, bytes.size() - h.data_offset), 0);
  }

  // Zero rows is a valid NumPy file; the readers here refuse it.
  write_npy_matrix(dir.file("z.npy"), static_cast<const float*>(nullptr), 0, 3);
  EXPECT_EQ(read_npy_header(dir.file("z.npy")).shape, (std::vector<std::size_t>{0, 3}));
  expect_error([&] { read_npy_float_matrix(dir.file("z.npy")); }, dir.file("z.npy"),
               {"zero dimension"});
  expect_error([&] { write_npy_matrix(dir.file("c.npy"), f.data(), 2, 0); }, dir.file("c.npy"),
               {"0 columns"});
}

TEST(npyWrite, NumpyReadsWhatWeWrite) {
  const char* python = "/usr/bin/python3";
  if (::access(python, X_OK) != 0) GTEST_SKIP() << "no " << python;
  TempDir dir;
  auto f = DescriptorMatrix::floats(3, 4);
  for (std::size_t r = 0; r < 3; ++r)
    for (std::size_t c = 0; c < 4; ++c)
      f.mutable_vec(r)[c] = static_cast<float>(r * 4 + c) * 0.5f - 1.0f;
  write_npy(dir.file("f.npy"), f);
  auto b = DescriptorMatrix::binary(2, 100);
  for (std::size_t r = 0; r < 2; ++r)
    for (std::size_t k = 0; k < 100; ++k) b.set_bit(r, k, (k + r) % 3 == 0);
  write_npy(dir.file("b.npy"), b);
  const std::string script = dir.file("check.py");
  write_bytes(script,
              "import sys\n"
              "import numpy as np\n"
              "f = np.load(sys.argv[1])\n"
              "assert f.dtype == np.float32 and f.shape == (3, 4), (f.dtype, f.shape)\n"
              "assert f.tolist() == [[(r * 4 + c) * 0.5 - 1 for c in range(4)] for r in "
              "range(3)], f\n"
              "b = np.load(sys.argv[2])\n"
              "assert b.dtype == np.uint8 and b.shape == (2, 16), (b.dtype, b.shape)\n"
              "bits = np.unpackbits(b, axis=1, bitorder='little')\n"
              "want = [[int((k + r) % 3 == 0 and k < 100) for k in range(128)] for r in "
              "range(2)]\n"
              "assert bits.tolist() == want, bits\n");
  const std::string cmd =
      std::string(python) + " " + script + " " + dir.file("f.npy") + " " + dir.file("b.npy");
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

// --- float matrices (costs / similarities) ----------------------------------------------

TEST(npyMatrix, ReadsEveryValueDtype) {
  for (const char* name : {"f32_le_v2.npy", "f16_be.npy", "f64_be.npy", "f32_native.npy"}) {
    SCOPED_TRACE(name);
    const auto m = read_npy_float_matrix(fixture(name));
    ASSERT_EQ(m.rows, kN);
    ASSERT_EQ(m.cols, kD);
    for (std::size_t r = 0; r < kN; ++r)
      for (std::size_t c = 0; c < kD; ++c) EXPECT_EQ(m.at(r, c), float_value(r, c));
  }
  const auto u = read_npy_float_matrix(fixture("u8_codes4.npy"));
  ASSERT_EQ(u.rows, 6u);
  ASSERT_EQ(u.cols, 4u);
  for (std::size_t r = 0; r < 6; ++r)
    for (std::size_t j = 0; j < 4; ++j) EXPECT_EQ(u.at(r, j), static_cast<float>(byte_value(r, j)));
  const auto v = read_npy_float_matrix(fixture("f32_vec.npy"));
  EXPECT_EQ(v.rows, 1u);
  EXPECT_EQ(v.cols, kD);
}

TEST(npyMatrix, NanIsRefusedInfinityOnlyWhenAllowed) {
  const std::string nan_path = fixture("f32_nan.npy");
  expect_error([&] { read_npy_float_matrix(nan_path); }, nan_path, {"nan at row 2, column 3"});
  expect_error([&] { read_npy_float_matrix(nan_path, true); }, nan_path,
               {"nan at row 2, column 3"});
  const std::string inf_path = fixture("f64_inf.npy");
  expect_error([&] { read_npy_float_matrix(inf_path); }, inf_path, {"inf at row 4, column 6"});
  const auto m = read_npy_float_matrix(inf_path, true);
  EXPECT_EQ(m.at(4, 6), std::numeric_limits<float>::infinity());
  EXPECT_EQ(m.at(0, 0), float_value(0, 0));
}

TEST(npyMatrix, Float64NearTheFloat32Limit) {
  TempDir dir;
  const std::vector<double> edge = {3.4028235e38, -3.4028235e38, 1e-50};
  write_npy_matrix(dir.file("edge.npy"), edge.data(), 1, 3);
  const auto m = read_npy_float_matrix(dir.file("edge.npy"));
  EXPECT_EQ(m.at(0, 0), std::numeric_limits<float>::max());
  EXPECT_EQ(m.at(0, 1), -std::numeric_limits<float>::max());
  EXPECT_EQ(m.at(0, 2), 0.0f);
  const std::vector<double> over = {1.0, 3.41e38};
  write_npy_matrix(dir.file("over.npy"), over.data(), 2, 1);
  expect_error([&] { read_npy_float_matrix(dir.file("over.npy")); }, dir.file("over.npy"),
               {"out of float32 range", "row 1, column 0"});
}

TEST(npyMatrix, RefusesCodesAndBadLayouts) {
  expect_error([&] { read_npy_float_matrix(fixture("u64_le.npy")); }, fixture("u64_le.npy"),
               {"'<u8'", "not a value matrix"});
  expect_error([&] { read_npy_float_matrix(fixture("f32_fortran.npy")); },
               fixture("f32_fortran.npy"), {"Fortran-order"});
  expect_error([&] { read_npy_float_matrix(fixture("object.npy")); }, fixture("object.npy"),
               {"object arrays"});
}

}  // namespace
}  // namespace seqloc
