// float16 storage of float descriptors (DescriptorMatrix::is_float16, build-map --float16):
// the conversions against the plain scalar decoder (half_to_float), the distance kernels and
// candidate indexes on float16 rows against the same rows decoded to float32, the .npy '<f2'
// round trip (copied and memory-mapped), the map format (version 2 only for float16 maps,
// bad files named), and the Localizer's answers on a float16 map against the float32 one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <zlib.h>

#include "engine/localizer.hpp"
#include "engine/localizer_config.hpp"
#include "features/distance.hpp"
#include "hashing/candidate_index.hpp"
#include "io/npy.hpp"
#include "maps/map_io.hpp"
#include "hashing_test_util.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;
using test::unit_vectors;
using test::vector_map;

bool same_float(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(Float16, DecodingEveryBitPatternMatchesThePlainDecoder) {
  std::vector<std::uint16_t> all(65536);
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint16_t>(i);
  std::vector<float> out(all.size());
  float16_to_float32(all.data(), out.data(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i)
    ASSERT_TRUE(same_float(out[i], half_to_float(all[i]))) << "bits " << i;
}

TEST(Float16, EncodingRoundsToTheNearestAndKeepsExactValues) {
  // Every finite float16 survives float32 and back unchanged.
  std::vector<float> values;
  std::vector<std::uint16_t> bits;
  for (std::uint32_t h = 0; h < 65536; ++h)
    if ((h & 0x7C00u) != 0x7C00u) {
      bits.push_back(static_cast<std::uint16_t>(h));
      values.push_back(half_to_float(static_cast<std::uint16_t>(h)));
    }
  std::vector<std::uint16_t> back(values.size());
  float32_to_float16(values.data(), back.data(), values.size());
  EXPECT_EQ(back, bits);
  // Random values land on a nearest float16: no finite float16 is closer.
  std::mt19937_64 rng(3);
  std::normal_distribution<float> g(0, 2);
  for (int i = 0; i < 20000; ++i) {
    const float x = g(rng);
    std::uint16_t h = 0;
    float32_to_float16(&x, &h, 1);
    const float got = half_to_float(h);
    const float up = half_to_float(static_cast<std::uint16_t>(h + 1));
    const float down = half_to_float(static_cast<std::uint16_t>(h - 1));
    EXPECT_LE(std::fabs(got - x), std::fabs(up - x)) << x;
    EXPECT_LE(std::fabs(got - x), std::fabs(down - x)) << x;
  }
}

TEST(Float16, MatrixConversionsAndTheirErrors) {
  const DescriptorMatrix f = unit_vectors(7, 33, 1);
  const DescriptorMatrix h = f.to_float16();
  EXPECT_TRUE(h.is_float16());
  EXPECT_EQ(h.kind(), DescriptorKind::Float);
  EXPECT_EQ(h.rows(), 7u);
  EXPECT_EQ(h.dims(), 33u);
  EXPECT_EQ(h.row_bytes(), 66u);
  EXPECT_EQ(h.storage_name(), "float16");
  const DescriptorMatrix back = h.to_float32();
  std::vector<float> row(33);
  for (std::size_t r = 0; r < 7; ++r) {
    h.row_floats(r, row.data());
    for (std::size_t d = 0; d < 33; ++d) {
      EXPECT_EQ(row[d], half_to_float(h.half_vec(r)[d]));
      EXPECT_EQ(back.vec(r)[d], row[d]);
      EXPECT_NEAR(row[d], f.vec(r)[d], 1e-3f);  // 11 significant bits of a value below 1
    }
  }
  EXPECT_TRUE(same_contents(back.to_float16(), h));
  EXPECT_FALSE(same_contents(back, h));  // same numbers, other storage
  EXPECT_TRUE(same_contents(h.copy_rows(2, 3).to_float32(), back.copy_rows(2, 3)));
  // vec() refuses float16 rows with a message (code not taught float16 fails loudly).
  EXPECT_NE(test::error_message([&] { (void)h.vec(0); }).find("float16"), std::string::npos);
  EXPECT_THROW((void)f.half_vec(0), Error);
  DescriptorMatrix big = DescriptorMatrix::floats(2, 3);
  big.mutable_vec(1)[2] = 70000.0f;
  const std::string msg = test::error_message([&] { (void)big.to_float16(); });
  EXPECT_NE(msg.find("row 1, column 2"), std::string::npos) << msg;
  EXPECT_THROW((void)test::random_codes(2, 64, 1).to_float16(), Error);
}

TEST(Float16, DistancesOnFloat16RowsAreThoseOfTheDecodedRows) {
  // 7: one short row; 512 and 4096: NetVLAD-like, several rows per decoded block and one.
  for (const std::size_t dims : {7u, 512u, 4096u}) {
    const DescriptorMatrix h = unit_vectors(70, dims, dims).to_float16();
    const DescriptorMatrix ref = h.to_float32();
    const DescriptorMatrix q = unit_vectors(3, dims, dims + 1);
    for (const FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine, FloatMetric::L1}) {
      for (std::size_t i = 0; i < q.rows(); ++i) {
        const std::vector<float> got = float_one_to_many(q.vec(i), h, metric);
        const std::vector<float> want = float_one_to_many(q.vec(i), ref, metric);
        ASSERT_EQ(got, want) << dims << " " << to_string(metric);
        for (std::size_t r = 0; r < h.rows(); r += 13)
          EXPECT_EQ(float_distance(q.vec(i), h, r, metric),
                    float_distance(q.vec(i), ref.vec(r), dims, metric));
      }
      const FloatDistanceMatrix a = float_many_to_many(q, h, metric);
      const FloatDistanceMatrix b = float_many_to_many(q, ref, metric);
      EXPECT_TRUE(a == b) << dims << " " << to_string(metric);
    }
  }
}

TEST(Float16, CandidateIndexesGiveTheDecodedMapsCandidates) {
  // Over the indexes' exact-scan size (2000) so that the kd-trees and LSH tables are used.
  const DescriptorMatrix h = unit_vectors(3000, 64, 11).to_float16();
  const DescriptorMatrix ref = h.to_float32();
  const DescriptorMatrix q = unit_vectors(15, 64, 12);
  for (const char* spec : {"exact", "kdtree:trees=4,checks=128", "lsh:tables=6,key=8,probe=1"})
    test::expect_same_index_answers(spec, h, ref, q);
  // A float16 query against a float32 map reads as its decoded rows too.
  auto e = make_candidate_index("exact", FloatMetric::Cosine);
  e->add_sequence(ref);
  const DescriptorMatrix qh = ref.copy_rows(100, 2).to_float16();
  EXPECT_EQ(e->search(qh, 1, 1)[0].frame.frame, 101u);
  // The kd-trees refuse a map mixing the two storages.
  auto k = make_candidate_index("kdtree:trees=2", FloatMetric::L2);
  k->add_sequence(h);
  EXPECT_THROW(k->add_sequence(ref), Error);
}

TEST(Float16, NpyRoundTripCopiedAndMapped) {
  TempDir tmp;
  const DescriptorMatrix h = unit_vectors(9, 20, 5).to_float16();
  const std::string p = tmp.file("h.npy");
  write_npy(p, h);
  EXPECT_EQ(read_npy_header(p).descr, "<f2");
  for (const bool mapped : {false, true}) {
    NpyReadOptions o;
    o.keep_float16 = true;
    o.memory_map = mapped;
    const DescriptorMatrix back = read_npy_descriptors(p, o);
    EXPECT_TRUE(same_contents(back, h));
    EXPECT_EQ(is_memory_mapped(back), mapped);
  }
  // Without keep_float16: float32, the decoded values (as before float16 storage existed).
  EXPECT_TRUE(same_contents(read_npy_descriptors(p), h.to_float32()));
  // A NaN in the float16 data is refused naming row and column, mapped or copied.
  {
    std::fstream io(p, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(read_npy_header(p).data_offset + 2 * (3 * 20 + 4)));
    const std::uint16_t nan = 0x7E00;
    io.write(reinterpret_cast<const char*>(&nan), 2);
  }
  for (const bool mapped : {false, true}) {
    NpyReadOptions o;
    o.keep_float16 = true;
    o.memory_map = mapped;
    const std::string msg = test::error_message([&] { (void)read_npy_descriptors(p, o); });
    EXPECT_NE(msg.find("row 3, column 4"), std::string::npos) << msg;
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
  }
}

TEST(Float16, ChecksumOfABigFileInPiecesIsTheOnePassChecksum) {
  // Loads check a float16 map's 8 GB file in pieces on every core; small pieces here.
  TempDir tmp;
  const std::string p = tmp.file("bytes.bin");
  {
    std::ofstream out(p, std::ios::binary);
    std::mt19937_64 rng(4);
    for (int i = 0; i < 100'003; ++i) {
      const auto v = static_cast<char>(rng());
      out.write(&v, 1);
    }
  }
  const std::uint32_t one = file_crc32(p, 0);
  EXPECT_EQ(file_crc32(p, 4096), one);
  EXPECT_EQ(file_crc32(p, 50'000), one);
  EXPECT_EQ(file_crc32(p), one);
  // zlib's one-pass CRC of the bytes (the manifest's value): 'bytes.bin' written above.
  std::ifstream in(p, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(one, static_cast<std::uint32_t>(::crc32(0, reinterpret_cast<const Bytef*>(bytes.data()),
                                                   static_cast<uInt>(bytes.size()))));
}


std::string manifest_of(const std::string& dir) { return test::slurp(dir + "/manifest.yaml"); }

TEST(Float16, MapsSaveAsVersion2LoadMappedAndConvertAddedDrives) {
  TempDir tmp;
  const DescriptorMatrix f = unit_vectors(50, 16, 7);
  Map map = vector_map(f);
  save_map(map, tmp.file("f32"));
  EXPECT_NE(manifest_of(tmp.file("f32")).find("format_version: 1"), std::string::npos);
  map.set_float16(true);
  EXPECT_TRUE(map.sequence(0).descriptors().is_float16());
  // A float32 drive added to a float16 map is converted.
  SequenceParts more;
  more.name = "more";
  more.descriptors = unit_vectors(5, 16, 8);
  map.add_sequence(Sequence(std::move(more)));
  EXPECT_TRUE(map.sequence(1).descriptors().is_float16());
  save_map(map, tmp.file("f16"));
  const std::string text = manifest_of(tmp.file("f16"));
  // Version 2: a seqloc that reads only version 1 refuses it by its number.
  EXPECT_NE(text.find("format_version: 2"), std::string::npos) << text;
  EXPECT_NE(text.find("descriptor_storage: float16"), std::string::npos) << text;
  EXPECT_EQ(read_npy_header(tmp.file("f16") + "/drive.descriptors.npy").descr, "<f2");
  const Map back = load_map(tmp.file("f16"));
  EXPECT_TRUE(back.float16());
  ASSERT_EQ(back.sequence_count(), 2u);
  EXPECT_TRUE(is_memory_mapped(back.sequence(0).descriptors()));
  EXPECT_TRUE(same_contents(back.sequence(0).descriptors(), f.to_float16()));
  EXPECT_TRUE(same_contents(back.sequence(1).descriptors(), map.sequence(1).descriptors()));
  EXPECT_EQ(back.descriptor_bytes() * 2, load_map(tmp.file("f32")).descriptor_bytes() + 5 * 16 * 4);
  // Binary maps have no float16 form.
  Map bin = test::binary_map(64);
  EXPECT_THROW(bin.set_float16(true), Error);
}

TEST(Float16, BadFloat16MapsAreRefusedNamingTheFile) {
  TempDir tmp;
  Map map = vector_map(unit_vectors(40, 16, 9));
  map.set_float16(true);
  const std::string dir = tmp.file("m");
  save_map(map, dir);
  const std::string npy = dir + "/drive.descriptors.npy";
  // Truncated descriptors: the size check names the file.
  fs::resize_file(npy, fs::file_size(npy) - 64);
  std::string msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find(npy), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  // The manifest says float16 but the file holds float32 (same name, resealed manifest).
  save_map(vector_map(unit_vectors(40, 16, 9)), tmp.file("f32"));
  fs::copy_file(tmp.file("f32") + "/drive.descriptors.npy", npy,
                fs::copy_options::overwrite_existing);
  std::string text = manifest_of(dir), f32text = manifest_of(tmp.file("f32"));
  const auto desc = test::descriptors_entry;
  text.replace(text.find(desc(text)), desc(text).size(), desc(f32text));
  std::ofstream(dir + "/manifest.yaml") << text;
  msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find(npy), std::string::npos) << msg;
  EXPECT_NE(msg.find("float32 descriptors, the manifest says float16"), std::string::npos) << msg;
  // Version 2 without its storage key, and a storage this version does not know.
  text = manifest_of(tmp.file("f32"));
  std::string v2 = text;
  v2.replace(v2.find("format_version: 1"), 17, "format_version: 2");
  std::ofstream(tmp.file("f32") + "/manifest.yaml") << v2;
  msg = test::error_message([&] { (void)load_map(tmp.file("f32")); });
  EXPECT_NE(msg.find("descriptor_storage"), std::string::npos) << msg;
  v2.replace(v2.find("format_version: 2"), 17, "format_version: 2\ndescriptor_storage: bfloat16");
  std::ofstream(tmp.file("f32") + "/manifest.yaml") << v2;
  msg = test::error_message([&] { (void)load_map(tmp.file("f32")); });
  EXPECT_NE(msg.find("'bfloat16'"), std::string::npos) << msg;
}

// configs/default.yaml (the speed model) on the same world (512-d): its off-map decision must not take the
// drive's passing a background sample frame for leaving the map. Before the sample left
// out the query's own match (BackgroundSample) it answered "no match" 3-4 queries at each
// of them: 568 of 600 right; now 600.
TEST(Float16, TheSpeedModelFollowsACleanFloatDrivePastItsBackgroundFrames) {
  const std::size_t dims = 512;
  const DescriptorMatrix m = unit_vectors(3'000, dims, 21);
  const Map map = vector_map(m);
  std::mt19937_64 rng(22);
  std::normal_distribution<float> g(0, 0.5f / std::sqrt(static_cast<float>(dims)));
  DescriptorMatrix queries = DescriptorMatrix::floats(600, dims);
  for (std::size_t q = 0; q < queries.rows(); ++q)
    for (std::size_t d = 0; d < dims; ++d) queries.mutable_vec(q)[d] = m.vec(700 + q)[d] + g(rng);
  const LocalizerConfig cfg =
      load_localizer_config(std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml");
  ASSERT_GT(cfg.search.off_map_margin, 0.0f);
  ASSERT_GT(cfg.search.background_frames, 0u);
  Localizer loc(map, cfg);
  std::size_t right = 0;
  for (std::size_t q = 0; q < queries.rows(); ++q) {
    const LocalizeResult x = loc.localize(queries, q);
    right += x.matched && x.match.frame + 2 >= 700 + q && x.match.frame <= 702 + q;
  }
  EXPECT_GE(right, 594u);  // of 600
}

// The synthetic float world of the relocalization tests: a drive along 3000 random unit
// vectors, queries their noisy copies; the Localizer with the shipped config on the float32
// map and on its float16 copy.
TEST(Float16, TheLocalizerOnAFloat16MapAnswersAsOnTheFloat32One) {
  for (const std::size_t dims : {64u, 512u}) {
    const DescriptorMatrix m = unit_vectors(3'000, dims, 21);
    const Map f32 = vector_map(m);
    Map f16 = vector_map(m);
    f16.set_float16(true);
    std::mt19937_64 rng(22);
    std::normal_distribution<float> g(0, 0.5f / std::sqrt(static_cast<float>(dims)));
    DescriptorMatrix queries = DescriptorMatrix::floats(600, dims);
    for (std::size_t q = 0; q < queries.rows(); ++q)
      for (std::size_t d = 0; d < dims; ++d) queries.mutable_vec(q)[d] = m.vec(700 + q)[d] + g(rng);
    const LocalizerConfig cfg;  // the shipped defaults
    Localizer a(f32, cfg), b(f16, cfg);
    std::size_t right32 = 0, right16 = 0, same = 0;
    for (std::size_t q = 0; q < queries.rows(); ++q) {
      const LocalizeResult x = a.localize(queries, q), y = b.localize(queries, q);
      right32 += x.matched && x.match.frame + 2 >= 700 + q && x.match.frame <= 702 + q;
      right16 += y.matched && y.match.frame + 2 >= 700 + q && y.match.frame <= 702 + q;
      same += x.matched == y.matched && x.match.frame == y.match.frame;
    }
    std::printf("%zu-d: float32 %zu right, float16 %zu right, %zu of %zu answers equal\n", dims,
                right32, right16, same, queries.rows());
    EXPECT_GE(right32, queries.rows() * 95 / 100);
    const double diff = std::fabs(static_cast<double>(right32) - static_cast<double>(right16)) /
                        static_cast<double>(queries.rows());
    EXPECT_LE(diff, 0.005) << dims;
  }
}

}  // namespace
}  // namespace seqloc
