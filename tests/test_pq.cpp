// PQ storage of float descriptors (io/pq_codebook, features/pq, build-map --pq): the codebook's
// checks, k-means training (reproducible, exact on data it can represent, nearest-centroid
// encoding against a brute-force oracle), the asymmetric distance table against the plain
// distance of the decoded vectors, PQ matrices, costs and candidate indexes against their
// decoded float32 copies, the map format (version 3, bad files named) and the Localizer's
// answers on a PQ map against the float32 map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/core/utility.hpp>

#include "engine/localizer.hpp"
#include "features/pq.hpp"
#include "graph/cost_sources.hpp"
#include "hashing/auto_index.hpp"
#include "hashing/candidate_index.hpp"
#include "io/checksum.hpp"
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

std::shared_ptr<const PqCodebook> train(const DescriptorMatrix& m, std::size_t msub,
                                        std::uint64_t seed = 1) {
  PqTrainOptions o;
  o.subquantizers = msub;
  o.seed = seed;
  return train_pq({&m}, o);
}

std::vector<float> decoded(const DescriptorMatrix& m, std::size_t row) {
  std::vector<float> v(m.dims());
  m.row_floats(row, v.data());
  return v;
}

TEST(Pq, CodebookChecksItsShapeAndValues) {
  EXPECT_THROW(PqCodebook(0, 1, {}), Error);
  EXPECT_THROW(PqCodebook(10, 3, std::vector<float>(3 * 256 * 3)), Error);  // 3 does not divide 10
  EXPECT_THROW(PqCodebook(8, 2, std::vector<float>(2 * 256 * 4 - 1)), Error);
  std::vector<float> c(2 * 256 * 4, 0.5f);
  c[700] = std::nanf("");
  const std::string msg = test::error_message([&] { PqCodebook(8, 2, c); });
  EXPECT_NE(msg.find("NaN"), std::string::npos) << msg;
  // Decoding: block b of the vector is centroid code[b] of block b.
  std::vector<float> v(2 * 256 * 4);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i);
  const PqCodebook cb(8, 2, v);
  const std::uint8_t code[2] = {3, 250};
  float out[8];
  cb.decode(code, out);
  for (std::size_t d = 0; d < 4; ++d) {
    EXPECT_EQ(out[d], static_cast<float>(3 * 4 + d));
    EXPECT_EQ(out[4 + d], static_cast<float>((256 + 250) * 4 + d));
    EXPECT_EQ(cb.component(code, 4 + d), out[4 + d]);
  }
  EXPECT_FLOAT_EQ(cb.squared_norms()[1], 4.f * 4 + 5 * 5 + 6 * 6 + 7 * 7);
}

TEST(Pq, TrainingIsReproducibleAndExactOnDataItCanHold) {
  // Every block of every row is one of 16 prototypes: 256 centroids hold them exactly.
  const std::size_t dims = 32, msub = 4, dsub = dims / msub;
  std::mt19937_64 rng(5);
  std::normal_distribution<float> g(0, 1);
  std::vector<std::vector<float>> proto(msub * 16, std::vector<float>(dsub));
  for (auto& p : proto)
    for (auto& x : p) x = g(rng);
  DescriptorMatrix m = DescriptorMatrix::floats(3000, dims);
  for (std::size_t r = 0; r < m.rows(); ++r)
    for (std::size_t b = 0; b < msub; ++b) {
      const std::vector<float>& p = proto[b * 16 + rng() % 16];
      std::copy(p.begin(), p.end(), m.mutable_vec(r) + b * dsub);
    }
  const auto cb = train(m, msub);
  EXPECT_TRUE(*cb == *train(m, msub)) << "the same inputs give the same codebook";
  EXPECT_FALSE(*cb == *train(m, msub, 2)) << "the seed matters";
  const DescriptorMatrix codes = pq_encode(m, cb);
  ASSERT_TRUE(codes.is_pq());
  for (std::size_t r = 0; r < m.rows(); r += 7) {
    const std::vector<float> v = decoded(codes, r);
    for (std::size_t d = 0; d < dims; ++d) ASSERT_NEAR(v[d], m.vec(r)[d], 1e-5f) << r << " " << d;
  }
}

TEST(Pq, TrainingAndEncodingDoNotDependOnTheThreadCount) {
  const DescriptorMatrix m = unit_vectors(3000, 64, 13);
  const int threads = cv::getNumThreads();
  const auto many = train(m, 16);
  const DescriptorMatrix codes_many = pq_encode(m, many);
  cv::setNumThreads(1);
  const auto one = train(m, 16);
  const DescriptorMatrix codes_one = pq_encode(m, one);
  cv::setNumThreads(threads);
  EXPECT_TRUE(*many == *one);
  EXPECT_TRUE(same_contents(codes_many, codes_one));
  // A row's code does not depend on where it sits in a batch.
  const DescriptorMatrix part = pq_encode(m.copy_rows(777, 300), many);
  EXPECT_EQ(std::memcmp(part.pq_code(0), codes_many.pq_code(777), 300 * 16), 0);
}

TEST(Pq, EncodingPicksTheNearestCentroidAndTrainingLowersTheError) {
  const DescriptorMatrix m = unit_vectors(2000, 64, 3);
  const auto cb = train(m, 16);
  const DescriptorMatrix codes = pq_encode(m, cb);
  double err = 0, norm = 0;
  for (std::size_t r = 0; r < m.rows(); ++r) {
    for (std::size_t b = 0; b < 16; ++b) {
      // Brute force over the 256 centroids of the block.
      float best = INFINITY;
      for (std::size_t k = 0; k < 256; ++k)
        best = std::min(best, float_distance(m.vec(r) + b * 4, cb->centroid(b, k), 4, FloatMetric::L2));
      const float got = float_distance(m.vec(r) + b * 4, cb->centroid(b, codes.pq_code(r)[b]), 4,
                                       FloatMetric::L2);
      ASSERT_LE(got, best + 1e-5f) << "row " << r << " block " << b;
    }
    const std::vector<float> v = decoded(codes, r);
    for (std::size_t d = 0; d < 64; ++d)
      err += (v[d] - m.vec(r)[d]) * (v[d] - m.vec(r)[d]), norm += m.vec(r)[d] * m.vec(r)[d];
  }
  // Random 4-d blocks, 256 centroids: about a fifth of the energy is left (0 codes: all of it).
  EXPECT_LT(err / norm, 0.35) << err / norm;
  // Bad input is named.
  PqTrainOptions o;
  o.subquantizers = 5;
  std::string msg = test::error_message([&] { (void)train_pq({&m}, o); });
  EXPECT_NE(msg.find("do not divide float 64"), std::string::npos) << msg;
  const DescriptorMatrix bin = test::random_codes(10, 64, 1);
  o.subquantizers = 8;
  msg = test::error_message([&] { (void)train_pq({&bin}, o); });
  EXPECT_NE(msg.find("binary"), std::string::npos) << msg;
  DescriptorMatrix nan = unit_vectors(300, 64, 4);
  nan.mutable_vec(123)[5] = std::nanf("");
  msg = test::error_message([&] { (void)train_pq({&nan}, o); });
  EXPECT_NE(msg.find("vector 123"), std::string::npos) << msg;
  msg = test::error_message([&] { (void)pq_encode(nan, cb); });
  EXPECT_NE(msg.find("vector 123"), std::string::npos) << msg;
  // A sample too big to hold is refused before anything is read (the rows are not there).
  std::vector<float> one(1024);
  const DescriptorMatrix huge = DescriptorMatrix::wrap_floats(one.data(), 2'000'000, 1024, nullptr);
  PqTrainOptions big;
  big.subquantizers = 8;
  big.sample = 2'000'000;
  msg = test::error_message([&] { (void)train_pq({&huge}, big); });
  EXPECT_NE(msg.find("GB; at most 4 GB is learnt from"), std::string::npos) << msg;
  // Fewer rows than centroids: every row is a centroid.
  const DescriptorMatrix few = unit_vectors(40, 64, 6);
  const DescriptorMatrix fc = pq_encode(few, train(few, 8));
  for (std::size_t r = 0; r < few.rows(); ++r) {
    const std::vector<float> v = decoded(fc, r);
    for (std::size_t d = 0; d < 64; ++d) ASSERT_NEAR(v[d], few.vec(r)[d], 1e-5f);
  }
}

TEST(Pq, TableDistancesAreThoseOfTheDecodedVectors) {
  // 7 x 1: one value a block; 64 / 8; 512 / 64 (NetVLAD-like blocks of 8).
  for (const auto& [dims, msub] : {std::pair<std::size_t, std::size_t>{7, 7}, {64, 8}, {512, 64}}) {
    const DescriptorMatrix m = unit_vectors(600, dims, dims);
    const DescriptorMatrix codes = pq_encode(m, train(m, msub));
    const DescriptorMatrix plain = codes.to_float32();
    const DescriptorMatrix q = unit_vectors(3, dims, dims + 1);
    for (const FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine, FloatMetric::L1}) {
      for (std::size_t i = 0; i < q.rows(); ++i) {
        const std::vector<float> got = float_one_to_many(q.vec(i), codes, metric);
        const std::vector<float> want = float_one_to_many(q.vec(i), plain, metric);
        const PqDistanceTable table(*codes.pq_codebook(), q.vec(i), metric);
        for (std::size_t r = 0; r < codes.rows(); ++r) {
          ASSERT_NEAR(got[r], want[r], 2e-5f * (1 + want[r])) << dims << " " << to_string(metric);
          ASSERT_EQ(table.distance(codes.pq_code(r)), got[r]);
        }
        for (std::size_t r = 0; r < codes.rows(); r += 37)
          EXPECT_EQ(float_distance(q.vec(i), codes, r, metric),
                    float_distance(q.vec(i), plain.vec(r), dims, metric));
      }
      EXPECT_TRUE(float_many_to_many(q, codes, metric) == float_many_to_many(q, plain, metric));
    }
  }
  // A zero query: cosine 1, as float_distance says.
  const DescriptorMatrix m = unit_vectors(300, 16, 2);
  const DescriptorMatrix codes = pq_encode(m, train(m, 4));
  const std::vector<float> zero(16, 0.0f);
  EXPECT_EQ(PqDistanceTable(*codes.pq_codebook(), zero.data(), FloatMetric::Cosine)
                .distance(codes.pq_code(0)),
            1.0f);
  std::vector<float> bad(16, 0.0f);
  bad[3] = INFINITY;
  EXPECT_THROW(PqDistanceTable(*codes.pq_codebook(), bad.data(), FloatMetric::L2), Error);
}

TEST(Pq, MatricesOfCodes) {
  const DescriptorMatrix m = unit_vectors(300, 64, 8);
  const auto cb = train(m, 8);
  const DescriptorMatrix codes = pq_encode(m, cb);
  EXPECT_EQ(codes.storage_name(), "pq");
  EXPECT_EQ(codes.kind(), DescriptorKind::Float);
  EXPECT_EQ(codes.dims(), 64u);
  EXPECT_EQ(codes.row_bytes(), 8u);
  EXPECT_FALSE(codes.is_float32());
  EXPECT_FALSE(codes.is_float16());
  EXPECT_THROW((void)codes.vec(0), Error);
  EXPECT_THROW((void)codes.half_vec(0), Error);
  EXPECT_THROW((void)m.pq_code(0), Error);
  EXPECT_TRUE(same_contents(codes, codes.clone()));
  const DescriptorMatrix part = codes.copy_rows(10, 5);
  EXPECT_TRUE(part.is_pq());
  EXPECT_EQ(std::memcmp(part.pq_code(0), codes.pq_code(10), 5 * 8), 0);
  const DescriptorMatrix f = codes.to_float32(), h = codes.to_float16();
  EXPECT_TRUE(f.is_float32());
  EXPECT_TRUE(h.is_float16());
  EXPECT_EQ(decoded(codes, 17), decoded(f, 17));
  // Another codebook with the same codes is another matrix.
  const DescriptorMatrix other = DescriptorMatrix::pq_from_bytes(
      DescriptorMatrix::wrap_binary(reinterpret_cast<const std::uint64_t*>(codes.pq_code(0)),
                                    codes.rows(), 64, nullptr),
      train(m, 8, 9));
  EXPECT_FALSE(same_contents(codes, other));
  // Codes as bytes: shared when the rows are 8-byte words, copied otherwise (M = 4).
  EXPECT_EQ(other.pq_code(0), codes.pq_code(0));
  const DescriptorMatrix m4 = pq_encode(m, train(m, 4));
  DescriptorMatrix bytes = DescriptorMatrix::binary(m4.rows(), 32);
  for (std::size_t r = 0; r < m4.rows(); ++r) std::memcpy(bytes.mutable_code(r), m4.pq_code(r), 4);
  const DescriptorMatrix back = DescriptorMatrix::pq_from_bytes(std::move(bytes), m4.pq_codebook());
  EXPECT_TRUE(same_contents(back, m4));
  const std::string msg = test::error_message(
      [&] { (void)DescriptorMatrix::pq_from_bytes(test::random_codes(3, 128, 1), cb); });
  EXPECT_NE(msg.find("PQ codes of 8 bytes expected, got 16-byte rows"), std::string::npos) << msg;
}

TEST(Pq, CostsAndCandidateIndexesOnCodesAreThoseOfTheDecodedMap) {
  // Over the indexes' exact-scan size (2000) so that the kd-trees are used.
  const DescriptorMatrix m = unit_vectors(3000, 64, 11);
  const DescriptorMatrix codes = pq_encode(m, train(m, 16));
  const DescriptorMatrix plain = codes.to_float32();
  const DescriptorMatrix q = unit_vectors(15, 64, 12);
  DescriptorCosts a({&codes}), b({&plain});
  std::vector<float> ca(3000), cb(3000);
  for (std::size_t i = 0; i < q.rows(); ++i) {
    a.set_query(q, i);
    b.set_query(q, i);
    a.costs(0, 0, 3000, ca.data());
    b.costs(0, 0, 3000, cb.data());
    ASSERT_EQ(ca, cb) << "the search's costs decode: the float32 numbers exactly";
    EXPECT_EQ(a.cost(0, 1234), cb[1234]);
  }
  for (const char* spec : {"exact", "kdtree:trees=4,checks=128"})
    test::expect_same_index_answers(spec, codes, plain, q, 1e-5f);
  // `auto` scans PQ codes at any size (kd-trees for float32 of the same shape).
  const auto cb4k = std::make_shared<const PqCodebook>(4096, 8, std::vector<float>(8 * 256 * 512, 0.f));
  const DescriptorMatrix big = DescriptorMatrix::pq_codes(5000, cb4k);
  const DescriptorMatrix big32 = DescriptorMatrix::floats(5000, 4096);
  AutoIndex autop(FloatMetric::L2), auto32(FloatMetric::L2);
  autop.add_sequence(big);
  auto32.add_sequence(big32);
  EXPECT_EQ(autop.chosen(), "exact");
  EXPECT_EQ(auto32.chosen(), "kdtree:trees=4,checks=256");
  // The kd-trees refuse codes of another codebook in the same map.
  auto k = make_candidate_index("kdtree:trees=2", FloatMetric::L2);
  k->add_sequence(codes);
  const DescriptorMatrix other = pq_encode(m, train(m, 16, 3));
  EXPECT_THROW(k->add_sequence(other), Error);
}

std::string manifest_of(const std::string& dir) { return test::slurp(dir + "/manifest.yaml"); }

TEST(Pq, MapsSaveAsVersion3LoadMappedAndEncodeAddedDrives) {
  TempDir tmp;
  const DescriptorMatrix f = unit_vectors(400, 32, 7);
  Map map = vector_map(f);
  const auto cb = train(f, 8);
  map.set_pq(cb);
  EXPECT_TRUE(map.sequence(0).descriptors().is_pq());
  EXPECT_THROW(map.set_float16(true), Error);
  // A float32 drive added to a PQ map is encoded with the map's codebook.
  SequenceParts more;
  more.name = "more";
  more.descriptors = unit_vectors(5, 32, 8);
  const DescriptorMatrix more_codes = pq_encode(more.descriptors, cb);
  map.add_sequence(Sequence(std::move(more)));
  EXPECT_TRUE(same_contents(map.sequence(1).descriptors(), more_codes));
  save_map(map, tmp.file("pq"));
  const std::string text = manifest_of(tmp.file("pq"));
  EXPECT_NE(text.find("format_version: 3"), std::string::npos) << text;
  EXPECT_NE(text.find("descriptor_storage: pq"), std::string::npos) << text;
  EXPECT_NE(text.find("subquantizers: 8"), std::string::npos) << text;
  EXPECT_EQ(read_npy_header(tmp.file("pq") + "/drive.descriptors.npy").descr, "|u1");
  EXPECT_EQ(fs::file_size(tmp.file("pq") + "/drive.descriptors.npy"), 128u + 400 * 8);
  const Map back = load_map(tmp.file("pq"));
  ASSERT_TRUE(back.pq());
  EXPECT_TRUE(*back.pq() == *cb);
  ASSERT_EQ(back.sequence_count(), 2u);
  EXPECT_TRUE(is_memory_mapped(back.sequence(0).descriptors()));
  EXPECT_TRUE(same_contents(back.sequence(0).descriptors(), map.sequence(0).descriptors()));
  EXPECT_TRUE(same_contents(back.sequence(1).descriptors(), more_codes));
  EXPECT_EQ(back.descriptor_bytes(), 405u * 8);
  EXPECT_EQ(map_format_version(back), 3);
  bool listed = false;
  for (const auto& file : map_files(tmp.file("pq"))) listed |= file.name == "pq_codebook.npy";
  EXPECT_TRUE(listed);
  // Saved again (the stored files linked), and back to float32 (the centroids).
  save_map(back, tmp.file("pq2"));
  EXPECT_TRUE(same_contents(load_map(tmp.file("pq2")).sequence(0).descriptors(),
                            map.sequence(0).descriptors()));
  Map plain = load_map(tmp.file("pq"));
  plain.set_pq(nullptr);
  EXPECT_TRUE(plain.sequence(0).descriptors().is_float32());
  EXPECT_EQ(decoded(plain.sequence(0).descriptors(), 3), decoded(map.sequence(0).descriptors(), 3));
  save_map(plain, tmp.file("f32"));
  EXPECT_NE(manifest_of(tmp.file("f32")).find("format_version: 1"), std::string::npos);
  // Codes of another codebook are decoded and encoded again; of an equal one, kept.
  SequenceParts other;
  other.name = "other";
  const auto cb2 = train(f, 8, 5);
  other.descriptors = pq_encode(unit_vectors(6, 32, 10), cb2);
  const DescriptorMatrix other_float = other.descriptors.to_float32();
  Map again = load_map(tmp.file("pq"));
  again.add_sequence(Sequence(std::move(other)));
  EXPECT_TRUE(same_contents(again.sequence(2).descriptors(), pq_encode(other_float, cb)));
  SequenceParts same;
  same.name = "same";
  same.descriptors = pq_encode(unit_vectors(6, 32, 11), std::make_shared<const PqCodebook>(*cb));
  const DescriptorMatrix same_codes = same.descriptors.clone();
  again.add_sequence(Sequence(std::move(same)));
  EXPECT_TRUE(same_contents(again.sequence(3).descriptors(), same_codes));
  // A map moved to another codebook: every sequence encoded again from its decoded rows.
  const DescriptorMatrix before = again.sequence(0).descriptors().to_float32();
  again.set_pq(cb2);
  EXPECT_TRUE(same_contents(again.sequence(0).descriptors(), pq_encode(before, cb2)));
  // M = 4 (rows not whole 64-bit words): the codes are copied on load, mapped or not.
  Map m4 = vector_map(f);
  m4.set_pq(train(f, 4));
  save_map(m4, tmp.file("m4"));
  for (const bool mapped : {true, false}) {
    LoadMapOptions lo;
    lo.memory_map = mapped;
    const Map b4 = load_map(tmp.file("m4"), lo);
    EXPECT_FALSE(is_memory_mapped(b4.sequence(0).descriptors()));
    EXPECT_TRUE(same_contents(b4.sequence(0).descriptors(), m4.sequence(0).descriptors()));
  }
  LoadMapOptions copied;
  copied.memory_map = false;
  EXPECT_FALSE(is_memory_mapped(load_map(tmp.file("pq"), copied).sequence(0).descriptors()));
  // Binary maps have no PQ form.
  Map bin = test::binary_map(64);
  EXPECT_THROW(bin.set_pq(cb), Error);
}

TEST(Pq, BadPqMapsAreRefusedNamingTheFile) {
  TempDir tmp;
  const DescriptorMatrix f = unit_vectors(300, 32, 9);
  Map map = vector_map(f);
  map.set_pq(train(f, 8));
  const std::string dir = tmp.file("m");
  save_map(map, dir);
  const std::string cpath = dir + "/pq_codebook.npy";
  const std::string good = manifest_of(dir);
  // A changed codebook: the checksum names it.
  {
    std::fstream io(cpath, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(500);
    io.put('\x7f');
  }
  std::string msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find(cpath), std::string::npos) << msg;
  EXPECT_NE(msg.find("checksum mismatch"), std::string::npos) << msg;
  // A codebook of another shape, resealed: the shape is named.
  write_npy_matrix(cpath, std::vector<float>(256 * 8 * 2, 0.f).data(), 256 * 8, 2);
  std::string text = good;
  const auto entry = [](const std::string& t) {
    const auto a = t.find("pq_codebook: ");
    return t.substr(a, t.find('\n', a) - a);
  };
  const std::string fixed = "pq_codebook: {file: pq_codebook.npy, bytes: " +
                            std::to_string(fs::file_size(cpath)) + ", crc32: \"" +
                            hex32(file_crc32(cpath)) + "\", subquantizers: 8}";
  text.replace(text.find(entry(text)), entry(text).size(), fixed);
  std::ofstream(dir + "/manifest.yaml") << text;
  msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find(cpath), std::string::npos) << msg;
  EXPECT_NE(msg.find("is 2048 x 2, a codebook of 8 blocks of float 32 is 2048 x 4"),
            std::string::npos) << msg;
  // A codebook of float64 values (the format says float32), resealed.
  {
    const std::vector<double> c64(256 * 8 * 4, 0.5);
    write_npy_matrix(cpath, c64.data(), 256 * 8, 4);
    std::string t = good;
    t.replace(t.find(entry(t)), entry(t).size(),
              "pq_codebook: {file: pq_codebook.npy, bytes: " + std::to_string(fs::file_size(cpath)) +
                  ", crc32: \"" + hex32(file_crc32(cpath)) + "\", subquantizers: 8}");
    std::ofstream(dir + "/manifest.yaml") << t;
    msg = test::error_message([&] { (void)load_map(dir); });
    EXPECT_NE(msg.find("holds '<f8' values; a PQ codebook is float32"), std::string::npos) << msg;
    std::ofstream(dir + "/manifest.yaml") << text;
    write_npy_matrix(cpath, std::vector<float>(256 * 8 * 2, 0.f).data(), 256 * 8, 2);
  }
  // Blocks that do not divide the dimension.
  std::string t2 = text;
  t2.replace(t2.find("subquantizers: 8"), 16, "subquantizers: 5");
  std::ofstream(dir + "/manifest.yaml") << t2;
  msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find("5 blocks do not divide"), std::string::npos) << msg;
  // Version 3 without its codebook, and a version from the future.
  std::string t3 = good;
  t3.replace(t3.find(entry(t3)), entry(t3).size() + 1, "");
  std::ofstream(dir + "/manifest.yaml") << t3;
  msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find("pq_codebook"), std::string::npos) << msg;
  std::string t4 = good;
  t4.replace(t4.find("format_version: 3"), 17, "format_version: 4");
  std::ofstream(dir + "/manifest.yaml") << t4;
  msg = test::error_message([&] { (void)load_map(dir); });
  EXPECT_NE(msg.find("format_version 4, but this seqloc reads only versions 1, 2 and 3"),
            std::string::npos) << msg;
  // Float32 descriptors where the manifest says PQ codes (file and manifest entry replaced).
  save_map(vector_map(f), tmp.file("f32"));
  std::ofstream(dir + "/manifest.yaml") << good;
  save_map(map, tmp.file("m2"));
  const std::string dir2 = tmp.file("m2"), good2 = manifest_of(dir2);
  fs::copy_file(tmp.file("f32") + "/drive.descriptors.npy", dir2 + "/drive.descriptors.npy",
                fs::copy_options::overwrite_existing);
  std::string t5 = manifest_of(dir2), f32text = manifest_of(tmp.file("f32"));
  const auto desc = test::descriptors_entry;
  t5.replace(t5.find(desc(t5)), desc(t5).size(), desc(f32text));
  std::ofstream(dir2 + "/manifest.yaml") << t5;
  msg = test::error_message([&] { (void)load_map(dir2); });
  EXPECT_NE(msg.find(dir2 + "/drive.descriptors.npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the manifest says PQ codes"), std::string::npos) << msg;
  // Rows of 16 bytes where the codes are 8 (the extra bytes zero: valid as padding bits).
  DescriptorMatrix wide = DescriptorMatrix::binary(300, 128);
  for (std::size_t r = 0; r < 300; ++r)
    std::memcpy(wide.mutable_code(r), map.sequence(0).descriptors().pq_code(r), 8);
  write_npy(dir2 + "/drive.descriptors.npy", wide);
  const std::string npy = dir2 + "/drive.descriptors.npy";
  std::string t6 = good2;
  const std::string entry6 = desc(t6);
  t6.replace(t6.find(entry6), entry6.size(),
             "descriptors: {file: drive.descriptors.npy, bytes: " + std::to_string(fs::file_size(npy)) +
                 ", crc32: \"" + hex32(file_crc32(npy)) + "\"}\n    ");
  std::ofstream(dir2 + "/manifest.yaml") << t6;
  msg = test::error_message([&] { (void)load_map(dir2); });
  EXPECT_NE(msg.find("|u1 rows of 16 values, the manifest says PQ codes (uint8, 8 bytes a frame)"),
            std::string::npos) << msg;
}

// The synthetic float world of the float16 test: a drive along 3000 random unit vectors,
// queries their noisy copies; the Localizer with the shipped config on the float32 map and
// on its PQ copy. Random vectors are the hardest data for PQ (no structure to learn).
TEST(Pq, TheLocalizerOnAPqMapAnswersAsOnTheFloat32One) {
  for (const auto& [dims, msub] : {std::pair<std::size_t, std::size_t>{64, 16}, {512, 64}}) {
    const DescriptorMatrix m = unit_vectors(3'000, dims, 21);
    const Map f32 = vector_map(m);
    Map pq = vector_map(m);
    pq.set_pq(train(m, msub));
    std::mt19937_64 rng(22);
    std::normal_distribution<float> g(0, 0.5f / std::sqrt(static_cast<float>(dims)));
    DescriptorMatrix queries = DescriptorMatrix::floats(600, dims);
    for (std::size_t q = 0; q < queries.rows(); ++q)
      for (std::size_t d = 0; d < dims; ++d) queries.mutable_vec(q)[d] = m.vec(700 + q)[d] + g(rng);
    const LocalizerConfig cfg;  // the shipped defaults
    Localizer a(f32, cfg), b(pq, cfg);
    std::size_t right32 = 0, rightpq = 0;
    for (std::size_t q = 0; q < queries.rows(); ++q) {
      const LocalizeResult x = a.localize(queries, q), y = b.localize(queries, q);
      right32 += x.matched && x.match.frame + 2 >= 700 + q && x.match.frame <= 702 + q;
      rightpq += y.matched && y.match.frame + 2 >= 700 + q && y.match.frame <= 702 + q;
    }
    std::printf("%zu-d, PQ %zu bytes: float32 %zu right, PQ %zu right of %zu\n", dims, msub,
                right32, rightpq, queries.rows());
    EXPECT_GE(right32, queries.rows() * 95 / 100);
    EXPECT_GE(rightpq, right32 - queries.rows() / 100) << dims;
  }
}

}  // namespace
}  // namespace seqloc
