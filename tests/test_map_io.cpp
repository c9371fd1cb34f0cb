// maps/map_io: save/load round trips, appending, atomic replacement, and every way a map
// on disk can be wrong (each with its own test and a check of the message).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <random>

#include <yaml-cpp/yaml.h>

#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "maps/map_io.hpp"
#include "maps/map_parse.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

DescriptorSpec ldb_spec(const std::string& selection = "even256") {
  DescriptorSpec s;
  s.kind = DescriptorKind::Binary;
  s.dims = 256;
  s.method = "ldb";
  s.channels = {"grey", "ii:0.48"};
  s.ldb_selection = selection;
  s.ldb_fingerprint = 0x7b0d23026a356f09ULL;
  return s;
}

using test::random_codes;

// A map with every kind of sequence and column: images (awkward paths, unknown positions,
// timestamps, a skipped image, index gaps), a video, descriptors only.
Map sample_map() {
  Map map(ldb_spec(), PositionFrame{PositionKind::LatLon, 59.9139, 10.7522});
  map.metadata() = {{"name", "sample"}, {"created", "2024-01-01T00:00:00Z"}, {"note", "a: b, c"}};
  {
    SequenceParts p;
    p.name = "day";
    p.condition = "sunny, \"bright\"";
    p.descriptors = random_codes(6, 256, 1);
    p.indices = {0, 1, 2, 4, 5, 6};
    p.timestamps = {0.0, 0.1, std::nan(""), 0.4, 1e9 + 0.123456789, 0.6};
    p.positions = {{0, 0}, {1.5, -2.25}, {}, {1e-7, 3.14159265358979}, {-1234.5678, 98765.4321},
                   {7, 7}};
    p.source_kind = SourceKind::Images;
    p.sources = PathPool::build(
        std::vector<std::string>{"/data/day/f0.png", "/data/day/f1,b.png", "/data/day/\"q\".png",
                                 "/data/day/f4.png", "/data/day/# f5.png", "/data/day/ f6 .png"});
    p.skipped = {{3, "/data/day/f3.png", "cannot read image (missing, corrupt or not an image)"}};
    map.add_sequence(Sequence(std::move(p)));
  }
  {
    SequenceParts p;
    p.name = "night.v2";
    p.condition = "night";
    p.descriptors = random_codes(4, 256, 2);
    p.indices = {0, 3, 6, 9};
    p.timestamps = {0.0, 0.1, 0.2, 0.3};
    p.positions = {{0.5, 0.5}, {1.5, -2}, {2, 2}, {}};
    p.source_kind = SourceKind::Video;
    p.video = "/videos/night drive.mp4";
    map.add_sequence(Sequence(std::move(p)));
  }
  {
    SequenceParts p;
    p.name = "npy_only";
    p.descriptors = random_codes(3, 256, 3);
    map.add_sequence(Sequence(std::move(p)));
  }
  map.add_correspondences({{{0, 0}, {1, 0}}, {{0, 1}, {1, 1}}, {{1, 1}, {2, 2}}, {{0, 5}, {2, 0}}});
  return map;
}

bool same_number(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void expect_same_sequence(const Sequence& a, const Sequence& b) {
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.condition(), b.condition());
  EXPECT_EQ(a.source_kind(), b.source_kind());
  EXPECT_EQ(a.video(), b.video());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(same_contents(a.descriptors(), b.descriptors()));
  EXPECT_EQ(a.sources(), b.sources());
  EXPECT_EQ(a.has_timestamps(), b.has_timestamps());
  EXPECT_EQ(a.has_positions(), b.has_positions());
  for (std::size_t r = 0; r < a.size(); ++r) {
    EXPECT_EQ(a.index(r), b.index(r));
    EXPECT_TRUE(same_number(a.timestamp(r), b.timestamp(r))) << a.name() << " row " << r;
    EXPECT_TRUE(same_number(a.position(r).x, b.position(r).x)) << a.name() << " row " << r;
    EXPECT_TRUE(same_number(a.position(r).y, b.position(r).y)) << a.name() << " row " << r;
    EXPECT_EQ(a.source(r), b.source(r));
  }
  ASSERT_EQ(a.skipped().size(), b.skipped().size());
  for (std::size_t k = 0; k < a.skipped().size(); ++k) {
    EXPECT_EQ(a.skipped()[k].index, b.skipped()[k].index);
    EXPECT_EQ(a.skipped()[k].path, b.skipped()[k].path);
    EXPECT_EQ(a.skipped()[k].problem, b.skipped()[k].problem);
  }
}

void expect_same_map(const Map& a, const Map& b) {
  EXPECT_EQ(a.descriptor_spec().mismatch(b.descriptor_spec()), "");
  EXPECT_TRUE(a.position_frame() == b.position_frame());
  EXPECT_EQ(a.metadata(), b.metadata());
  ASSERT_EQ(a.sequence_count(), b.sequence_count());
  for (std::size_t t = 0; t < a.sequence_count(); ++t)
    expect_same_sequence(a.sequence(t), b.sequence(t));
  EXPECT_EQ(a.correspondences(), b.correspondences());
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

void expect_message(const std::string& msg, std::initializer_list<const char*> parts) {
  for (const char* p : parts)
    EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

// Rewrites the manifest entry of `file` to its current size and CRC32, so that a test can
// change a data file and reach the content checks behind the size and checksum checks.
void reseal(const fs::path& dir, const std::string& file) {
  YAML::Node root = YAML::LoadFile((dir / "manifest.yaml").string());
  auto fix = [&](YAML::Node n) {
    if (n["file"].as<std::string>() != file) return;
    n["bytes"] = fs::file_size(dir / file);
    char buf[9];
    std::snprintf(buf, sizeof buf, "%08x", file_crc32((dir / file).string()));
    n["crc32"] = std::string(buf);
  };
  for (auto s : root["sequences"]) {
    fix(s["descriptors"]);
    fix(s["frames_file"]);
  }
  fix(root["correspondences"]);
  std::ofstream((dir / "manifest.yaml").string()) << YAML::Dump(root) << "\n";
}

void edit_manifest(const fs::path& dir, const std::function<void(YAML::Node&)>& edit) {
  YAML::Node root = YAML::LoadFile((dir / "manifest.yaml").string());
  edit(root);
  std::ofstream((dir / "manifest.yaml").string()) << YAML::Dump(root) << "\n";
}

std::vector<std::string> leftovers(const fs::path& parent) { return test::save_leftovers(parent); }

TEST(CsvReader, QuotesCommentsBlankLinesAndLineNumbers) {
  TempDir tmp;
  const std::string text =
      "a,b,c\r\n"
      "\n"
      "# a comment, with a comma\n"
      "1, two ,\"th,ree\"\r\n"
      "\"multi\nline\",\"say \"\"hi\"\"\",\n"
      "  last ,x,y";
  for (std::size_t pad : {std::size_t{0}, std::size_t{2} << 20}) {
    // Small files are read, files of a megabyte or more are mapped: both the same.
    std::string t = text;
    if (pad) t = std::string("# ") + std::string(pad, 'p') + "\n" + text;
    std::ofstream(tmp.file("t.csv"), std::ios::binary) << t;
    CsvReader csv(tmp.file("t.csv"));
    std::vector<std::string_view> f;
    const std::size_t first = pad ? 1 : 0;
    ASSERT_TRUE(csv.next(f));
    EXPECT_EQ(csv.line(), first + 1);
    EXPECT_EQ(std::vector<std::string>(f.begin(), f.end()),
              (std::vector<std::string>{"a", "b", "c"}));
    ASSERT_TRUE(csv.next(f));
    EXPECT_EQ(csv.line(), first + 4);
    EXPECT_EQ(std::vector<std::string>(f.begin(), f.end()),
              (std::vector<std::string>{"1", "two", "th,ree"}));
    ASSERT_TRUE(csv.next(f));
    EXPECT_EQ(csv.line(), first + 5);
    EXPECT_EQ(std::vector<std::string>(f.begin(), f.end()),
              (std::vector<std::string>{"multi\nline", "say \"hi\"", ""}));
    const std::vector<std::string_view> kept = f;  // fields outlive the next call
    ASSERT_TRUE(csv.next(f));
    EXPECT_EQ(csv.line(), first + 7);
    EXPECT_EQ(std::vector<std::string>(f.begin(), f.end()),
              (std::vector<std::string>{"last", "x", "y"}));
    EXPECT_EQ(kept[1], "say \"hi\"");
    EXPECT_FALSE(csv.next(f));
  }
}

TEST(CsvReader, TextInMemoryReadsAsTheFile) {
  // The fuzz targets parse bytes from memory: the same fields, lines and messages.
  TempDir tmp;
  const std::string text = "a;b\n\n\"x;y\";2\n#c\n3;4";
  std::ofstream(tmp.file("t.csv"), std::ios::binary) << text;
  CsvReader file(tmp.file("t.csv"));
  CsvReader memory("named.csv", text, CsvReader::InMemory{});
  std::vector<std::string_view> a, b;
  while (file.next(a)) {
    ASSERT_TRUE(memory.next(b));
    EXPECT_EQ(std::vector<std::string>(a.begin(), a.end()),
              std::vector<std::string>(b.begin(), b.end()));
    EXPECT_EQ(file.line(), memory.line());
  }
  EXPECT_FALSE(memory.next(b));
  EXPECT_EQ(memory.where(), "named.csv:5");
}

TEST(MapParse, FramesAndCorrespondencesFromMemoryNameTheirFile) {
  manifest::Manifest m;
  for (const char* name : {"day", "night"}) {
    manifest::ManifestSequence s;
    s.name = name;
    s.source = SourceKind::Descriptors;
    s.frames = 2;
    m.sequences.push_back(s);
  }
  m.pairs = 1;
  SequenceParts parts;
  CsvReader good("day.frames.csv", "index,timestamp,source,x,y\n0,0.5,,1,2\n3,,,,\n",
                 CsvReader::InMemory{});
  map_parse::parse_frames(good, m.sequences[0], parts);
  EXPECT_EQ(parts.indices, (std::vector<std::size_t>{0, 3}));
  ASSERT_EQ(parts.positions.size(), 2u);
  EXPECT_EQ(parts.positions[0].x, 1.0);
  EXPECT_TRUE(std::isnan(parts.timestamps[1]));
  SequenceParts more;
  CsvReader bad("day.frames.csv", "index,timestamp,source,x,y\n0,,,,\n1,,,,\n2,,,,\n",
                CsvReader::InMemory{});
  expect_message(message_of([&] { map_parse::parse_frames(bad, m.sequences[0], more); }),
                 {"day.frames.csv:4", "more rows than the 2 frames"});
  CsvReader pairs("correspondences.csv",
                  "sequence,frame,other_sequence,other_frame\nday,1,night,0\n",
                  CsvReader::InMemory{});
  const auto read = map_parse::parse_correspondences(pairs, m);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].a.frame, 1u);
  EXPECT_EQ(read[0].b.sequence, 1u);
  CsvReader within("correspondences.csv",
                   "sequence,frame,other_sequence,other_frame\nday,1,day,0\n",
                   CsvReader::InMemory{});
  expect_message(message_of([&] { map_parse::parse_correspondences(within, m); }),
                 {"correspondences.csv:2", "within one sequence"});
}

TEST(MapIo, LargeFramesFilesWithQuotedPathsRoundTrip) {
  // Over a megabyte of frames, so the loader maps the file; every 100th path needs quotes.
  Map map(ldb_spec());
  SequenceParts p;
  p.name = "big";
  const std::size_t n = 30000;
  p.descriptors = random_codes(n, 256, 11);
  std::vector<std::string> paths(n);
  p.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    paths[i] = "/data/a long folder name/drive/frame_" + std::to_string(i) +
               (i % 100 ? "" : ",\"q\"") + ".png";
    p.positions[i] = {0.1 * static_cast<double>(i), -1.0 / static_cast<double>(i + 1)};
  }
  p.source_kind = SourceKind::Images;
  p.sources = PathPool::build(paths);
  map.add_sequence(Sequence(std::move(p)));
  TempDir tmp;
  save_map(map, tmp.file("m"));
  ASSERT_GT(fs::file_size(tmp.file("m/big.frames.csv")), std::uintmax_t{1} << 20);
  expect_same_map(map, load_map(tmp.file("m")));
}

TEST(MapIo, RoundTripKeepsEverything) {
  TempDir tmp;
  const Map map = sample_map();
  const std::string dir = tmp.file("m");
  save_map(map, dir);
  const Map back = load_map(dir);
  expect_same_map(map, back);
  EXPECT_TRUE(is_memory_mapped(back.sequence(0).descriptors()));
  EXPECT_TRUE(leftovers(tmp.path()).empty());
  // Copy instead of map, and no checksum: the same map.
  LoadMapOptions o;
  o.memory_map = false;
  o.verify_checksums = false;
  const Map copy = load_map(dir, o);
  EXPECT_FALSE(is_memory_mapped(copy.sequence(0).descriptors()));
  expect_same_map(map, copy);
  // Saved again from the loaded map: byte-identical files.
  save_map(back, tmp.file("m2"));
  for (const char* f :
       {"day.frames.csv", "night.v2.frames.csv", "correspondences.csv", "day.descriptors.npy"})
    EXPECT_EQ(file_crc32((fs::path(dir) / f).string()), file_crc32(tmp.file("m2") + "/" + f)) << f;
}

TEST(MapIo, FloatDescriptorsAndThumbnailSpecRoundTrip) {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Float;
  spec.dims = 12;
  spec.method = "thumbnail";
  spec.channels = {"grey"};
  spec.thumbnail = {4, 3, 2, false};
  spec.group = 3;
  Map map(spec);
  SequenceParts p;
  p.name = "f";
  p.descriptors = DescriptorMatrix::floats(5, 12);
  for (std::size_t r = 0; r < 5; ++r)
    for (std::size_t c = 0; c < 12; ++c) p.descriptors.mutable_vec(r)[c] = 0.1f * r - 0.37f * c;
  map.add_sequence(Sequence(std::move(p)));
  TempDir tmp;
  save_map(map, tmp.file("m"));
  const Map back = load_map(tmp.file("m"), {true, true, &spec});
  expect_same_map(map, back);
}

TEST(MapIo, SpecFieldsRoundTrip) {
  DescriptorSpec ext;
  ext.kind = DescriptorKind::Float;
  ext.dims = 4096;
  ext.method = "external";
  for (const DescriptorSpec& s : {ldb_spec(), ext}) {
    const DescriptorSpec back = spec_from_fields(s.fields(), "test");
    EXPECT_EQ(back.mismatch(s), "");
  }
  auto f = ldb_spec().fields();
  f.emplace_back("colour", "yes");
  expect_message(message_of([&] { spec_from_fields(f, "m.yaml: descriptor"); }),
                 {"m.yaml: descriptor", "unknown key 'colour'"});
  f = ldb_spec().fields();
  f.erase(f.begin() + 1);  // dims
  expect_message(message_of([&] { spec_from_fields(f, "m.yaml: descriptor"); }),
                 {"missing key 'dims'"});
}

TEST(MapIo, AppendKeepsTheOldSequencesAndLinksTheirFiles) {
  TempDir tmp;
  const std::string dir = tmp.file("m");
  save_map(sample_map(), dir);
  struct stat before {};
  ASSERT_EQ(::stat((dir + "/day.descriptors.npy").c_str(), &before), 0);
  Map map = load_map(dir);
  SequenceParts p;
  p.name = "dusk";
  p.descriptors = random_codes(2, 256, 9);
  p.positions = {{0.25, 0.5}, {}};
  map.add_sequence(Sequence(std::move(p)));
  map.add_correspondences({{{3, 0}, {0, 0}}});
  save_map(map, dir, {true});
  EXPECT_TRUE(leftovers(tmp.path()).empty());
  const Map back = load_map(dir);
  const Map original = sample_map();
  ASSERT_EQ(back.sequence_count(), 4u);
  for (std::size_t t = 0; t < 3; ++t) expect_same_sequence(original.sequence(t), back.sequence(t));
  EXPECT_EQ(back.sequence(3).name(), "dusk");
  EXPECT_EQ(back.correspondence_count(), original.correspondence_count() + 1);
  struct stat after {};
  ASSERT_EQ(::stat((dir + "/day.descriptors.npy").c_str(), &after), 0);
  EXPECT_EQ(before.st_ino, after.st_ino) << "unchanged files are hard-linked, not rewritten";
}

TEST(MapIo, SaveRefusesToReplaceUnlessAsked) {
  TempDir tmp;
  const std::string dir = tmp.file("m");
  save_map(sample_map(), dir);
  expect_message(message_of([&] { save_map(sample_map(), dir); }), {dir.c_str(), "already exists"});
  fs::create_directories(tmp.file("notes"));
  std::ofstream(tmp.file("notes/todo.txt")) << "keep me";
  expect_message(message_of([&] { save_map(sample_map(), tmp.file("notes"), {true}); }),
                 {"notes", "not a seqloc map", "refusing"});
  EXPECT_TRUE(fs::exists(tmp.file("notes/todo.txt")));
  expect_message(message_of([&] { save_map(sample_map(), tmp.file("no/such/m")); }),
                 {"does not exist"});
  Map empty(ldb_spec());
  expect_message(message_of([&] { save_map(empty, tmp.file("e")); }), {"at least one sequence"});
  EXPECT_FALSE(fs::exists(tmp.file("e")));
  EXPECT_TRUE(leftovers(tmp.path()).empty());
}

TEST(MapIo, ReplacingAMapLeavesOnlyTheNewOne) {
  TempDir tmp;
  const std::string dir = tmp.file("m");
  save_map(sample_map(), dir);
  Map other(ldb_spec());
  SequenceParts p;
  p.name = "solo";
  p.descriptors = random_codes(3, 256, 5);
  other.add_sequence(Sequence(std::move(p)));
  save_map(other, dir + "/", {true});  // a trailing slash names the same folder
  EXPECT_TRUE(leftovers(tmp.path()).empty());
  EXPECT_FALSE(fs::exists(dir + "/day.frames.csv")) << "files of the old map are gone";
  const Map back = load_map(dir);
  ASSERT_EQ(back.sequence_count(), 1u);
  EXPECT_EQ(back.sequence(0).name(), "solo");
}

TEST(MapIo, SavingOverAMapKeepsItsFabMapModels) {
  TempDir tmp;
  const std::string dir = tmp.file("m");
  save_map(sample_map(), dir);
  std::ofstream(dir + "/grey.fabmap") << "a model";
  std::ofstream(dir + "/notes.txt") << "not the map's";
  Map again = load_map(dir);
  SequenceParts p;
  p.name = "more";
  p.descriptors = random_codes(3, 256, 6);
  again.add_sequence(Sequence(std::move(p)));
  save_map(again, dir, {true});
  EXPECT_EQ(test::slurp(dir + "/grey.fabmap"), "a model");
  EXPECT_FALSE(fs::exists(dir + "/notes.txt")) << "only *.fabmap files are carried over";
  EXPECT_EQ(load_map(dir).sequence_count(), again.sequence_count());
  EXPECT_TRUE(leftovers(tmp.path()).empty());
}

class BrokenMap : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.path() / "m";
    save_map(sample_map(), dir_.string());
  }
  std::string load_error(bool verify = true) {
    LoadMapOptions o;
    o.verify_checksums = verify;
    return message_of([&] { load_map(dir_.string(), o); });
  }
  TempDir tmp_;
  fs::path dir_;
};

TEST_F(BrokenMap, MissingFolderOrManifest) {
  expect_message(message_of([&] { load_map(tmp_.file("nope")); }), {"nope", "no such map folder"});
  fs::remove(dir_ / "manifest.yaml");
  expect_message(load_error(), {"not a seqloc map", "no manifest.yaml"});
}

TEST_F(BrokenMap, ManifestMissingKey) {
  edit_manifest(dir_, [](YAML::Node& r) { r.remove("positions"); });
  expect_message(load_error(), {"manifest.yaml", "missing key 'positions'"});
}

TEST_F(BrokenMap, ManifestMissingKeyInASequence) {
  edit_manifest(dir_, [](YAML::Node& r) { r["sequences"][1].remove("frames"); });
  expect_message(load_error(), {"manifest.yaml: sequences[1]", "missing key 'frames'"});
}

TEST_F(BrokenMap, ManifestUnknownKey) {
  edit_manifest(dir_, [](YAML::Node& r) { r["colour"] = "blue"; });
  expect_message(load_error(), {"manifest.yaml", "unknown key 'colour'"});
}

TEST_F(BrokenMap, ManifestOfAnotherVersion) {
  edit_manifest(dir_, [](YAML::Node& r) {
    r["format_version"] = 4;
    r["something_new"] = 1;  // a newer version's key must not hide the real reason
  });
  expect_message(load_error(),
                 {"manifest.yaml", "format_version 4", "reads only versions 1, 2 and 3"});
}

TEST_F(BrokenMap, ChecksumMismatch) {
  const fs::path f = dir_ / "night.v2.descriptors.npy";
  {
    std::fstream io(f.string(), std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(fs::file_size(f) - 3));
    io.put('\x5a');
  }
  expect_message(load_error(), {"night.v2.descriptors.npy", "checksum mismatch"});
  // Without the checksum pass the same-size file loads (that is what the flag is for).
  EXPECT_EQ(load_error(false), "(no error)");
}

TEST_F(BrokenMap, TruncatedNpyIsCaughtEvenWithoutChecksums) {
  const fs::path f = dir_ / "day.descriptors.npy";
  fs::resize_file(f, fs::file_size(f) - 32);
  expect_message(load_error(false),
                 {"day.descriptors.npy", "bytes, the manifest says", "truncated"});
  // And when the manifest is made to agree, the .npy reader itself refuses it.
  reseal(dir_, "day.descriptors.npy");
  expect_message(load_error(), {"day.descriptors.npy"});
}

TEST_F(BrokenMap, MissingDataFile) {
  fs::remove(dir_ / "correspondences.csv");
  expect_message(load_error(), {"correspondences.csv", "missing"});
}

TEST_F(BrokenMap, FramesFileWithANonNumber) {
  const fs::path f = dir_ / "day.frames.csv";
  std::ifstream in(f.string());
  std::string text((std::istreambuf_iterator<char>(in)), {});
  in.close();
  text.replace(text.find("1.5,-2.25"), 3, "1.x");
  std::ofstream(f.string()) << text;
  reseal(dir_, "day.frames.csv");
  expect_message(load_error(), {"day.frames.csv:3", "not two numbers"});
}

TEST_F(BrokenMap, FramesFileWithTooFewRows) {
  const fs::path f = dir_ / "npy_only.frames.csv";
  std::ofstream(f.string()) << "index,timestamp,source,x,y\n0,,,,\n1,,,,\n";
  reseal(dir_, "npy_only.frames.csv");
  expect_message(load_error(), {"npy_only.frames.csv", "has 2 frames, the manifest says 3"});
}

TEST_F(BrokenMap, CorrespondenceToAFrameThatIsNotThere) {
  std::ofstream((dir_ / "correspondences.csv").string())
      << "sequence,frame,other_sequence,other_frame\nday,0,night.v2,9\n";
  reseal(dir_, "correspondences.csv");
  expect_message(load_error(), {"correspondences.csv:2", "not a frame of 'night.v2'"});
}

TEST_F(BrokenMap, DescriptorSpecOtherThanTheConfigs) {
  const DescriptorSpec full = ldb_spec("full");
  LoadMapOptions o;
  o.expected_spec = &full;
  expect_message(message_of([&] { load_map(dir_.string(), o); }),
                 {"descriptor", "ldb_selection differs", "even256", "full"});
  const DescriptorSpec same = ldb_spec();
  o.expected_spec = &same;
  EXPECT_NO_THROW(load_map(dir_.string(), o));
}

}  // namespace
}  // namespace seqloc
