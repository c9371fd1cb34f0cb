// maps/map_lock and the versioned view of a map: one writer at a time, readers that see one
// version while another process saves, and leftovers of interrupted saves cleaned up.
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>

#include "io/error.hpp"
#include "maps/map_io.hpp"
#include "maps/map_lock.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

DescriptorSpec spec() {
  DescriptorSpec s;
  s.kind = DescriptorKind::Binary;
  s.dims = 64;
  s.method = "external";
  return s;
}

// Version v of a map: v + 1 sequences of 5 + v frames, metadata version = v, one
// correspondence per sequence pair. Every version differs in every file.
Map version(std::size_t v) {
  Map map(spec(), PositionFrame{});
  map.metadata()["version"] = std::to_string(v);
  for (std::size_t t = 0; t <= v % 4; ++t) {
    SequenceParts p;
    p.name = "s" + std::to_string(t);
    p.descriptors = test::random_codes(5 + v, 64, v * 10 + t);
    map.add_sequence(Sequence(std::move(p)));
  }
  std::vector<Correspondence> c;
  for (std::uint32_t t = 1; t < map.sequence_count(); ++t)
    c.push_back({{0, static_cast<std::uint32_t>(v % 5)}, {t, 0}});
  map.add_correspondences(c);
  return map;
}

std::vector<std::string> leftovers(const fs::path& parent) { return test::save_leftovers(parent); }

TEST(MapLock, SecondWriterFailsFastWithNoWait) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(1), m);
  const MapWriteLock first = MapWriteLock::acquire(m);
  EXPECT_TRUE(first.held());
  MapLockOptions o;
  o.wait = false;
  const std::string msg = test::error_message([&] { MapWriteLock::acquire(m, o); });
  EXPECT_NE(msg.find(m + ": another seqloc process (pid " + std::to_string(::getpid()) + ")"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("--no-wait"), std::string::npos) << msg;
}

TEST(MapLock, SecondWriterWaitsWithAMessageAndGetsTheLockWhenTheFirstEnds) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(1), m);
  auto first = std::make_unique<MapWriteLock>(MapWriteLock::acquire(m));
  std::atomic<bool> told{false}, got{false};
  std::string message;
  std::thread second([&] {
    MapLockOptions o;
    o.on_wait = [&](const std::string& s) {
      message = s;
      told = true;
    };
    const MapWriteLock l = MapWriteLock::acquire(m, o);
    got = true;
  });
  while (!told) std::this_thread::yield();
  EXPECT_FALSE(got);
  EXPECT_NE(message.find("waiting"), std::string::npos) << message;
  first.reset();
  second.join();
  EXPECT_TRUE(got);
}

TEST(MapLock, TheLockFileStaysTheSameAcrossSaves) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(1), m);
  const MapWriteLock lock = MapWriteLock::acquire(m);
  SaveMapOptions o;
  o.replace = true;
  o.lock = &lock;
  save_map(version(2), m, o);
  EXPECT_TRUE(lock.is(m + "/" + kMapLockFile));
  EXPECT_EQ(load_map(m).metadata().at("version"), "2");
  // Someone else's lock is refused.
  TempDir other;
  save_map(version(1), other.file("m"));
  const MapWriteLock wrong = MapWriteLock::acquire(other.file("m"));
  o.lock = &wrong;
  EXPECT_NE(test::error_message([&] { save_map(version(3), m, o); }).find("not this map's"),
            std::string::npos);
}

TEST(MapLock, SaveWithoutALockWaitsForTheHolder) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(1), m);
  auto holder = std::make_unique<MapWriteLock>(MapWriteLock::acquire(m));
  std::atomic<bool> saved{false};
  std::thread writer([&] {
    save_map(version(2), m, {true});
    saved = true;
  });
  // The writer cannot finish while the lock is held: the map stays at version 1.
  for (int i = 0; i < 50; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_FALSE(saved);
  EXPECT_EQ(load_map(m).metadata().at("version"), "1");
  holder.reset();
  writer.join();
  EXPECT_EQ(load_map(m).metadata().at("version"), "2");
}

TEST(MapLeftovers, NextSaveRemovesOnlyTemporariesNoLiveProcessHolds) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(1), m);
  // An interrupted save: its folder holds a link to the map's (unlocked) lock file.
  const fs::path dead = dir.path() / ".m.tmp-AAAAAA";
  fs::create_directory(dead);
  fs::create_hard_link(fs::path(m) / kMapLockFile, dead / kMapLockFile);
  std::ofstream(dead / "s0.descriptors.npy") << "partial";
  // An aside folder of a crash between the two renames.
  const fs::path aside = dir.path() / ".m.old-BBBBBB";
  fs::create_directory(aside);
  std::ofstream(aside / kMapLockFile) << "";
  // A save in progress of another process building a new map of the same name: its lock
  // file is held.
  const fs::path live = dir.path() / ".m.tmp-CCCCCC";
  fs::create_directory(live);
  const MapWriteLock live_lock =
      MapWriteLock::acquire_file((live / kMapLockFile).string(), "live");
  // No lock file: recent ones stay (a save in its first microseconds), old ones go.
  const fs::path recent = dir.path() / ".m.tmp-DDDDDD", old = dir.path() / ".m.tmp-EEEEEE";
  fs::create_directory(recent);
  fs::create_directory(old);
  fs::last_write_time(old, fs::file_time_type::clock::now() - std::chrono::minutes(5));
  // Another map's temporaries and unrelated names are not touched.
  const fs::path other = dir.path() / ".mm.tmp-FFFFFF", name = dir.path() / ".m.tmp-toolong";
  fs::create_directory(other);
  fs::create_directory(name);
  fs::last_write_time(other, fs::file_time_type::clock::now() - std::chrono::minutes(5));
  fs::last_write_time(name, fs::file_time_type::clock::now() - std::chrono::minutes(5));

  save_map(version(2), m, {true});
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_FALSE(fs::exists(aside));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(recent));
  EXPECT_FALSE(fs::exists(old));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_TRUE(fs::exists(name));
  EXPECT_EQ(load_map(m).metadata().at("version"), "2");
}

// A reader loading while another thread saves new versions in a loop sees one whole version
// every time: never an error, never files of two versions.
TEST(MapVersions, LoadsDuringAWriteLoopSeeOneVersion) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(0), m);
  std::atomic<bool> stop{false};
  std::atomic<std::size_t> saves{0};
  std::thread writer([&] {
    for (std::size_t v = 1; !stop; ++v) {
      save_map(version(v), m, {true});
      ++saves;
    }
  });
  std::size_t loads = 0, distinct = 0, mixed = 0;
  std::string last, failure;
  while (loads < 300 || saves < 20) {
    try {
      const Map map = load_map(m);
      const std::size_t v = std::stoul(map.metadata().at("version"));
      mixed += map.sequence_count() != v % 4 + 1 || map.sequence(0).size() != 5 + v ||
               map.correspondence_count() != v % 4;
      if (map.metadata().at("version") != last) ++distinct;
      last = map.metadata().at("version");
    } catch (const Error& e) {
      failure = e.what();
      break;
    }
    ++loads;
  }
  stop = true;
  writer.join();
  EXPECT_EQ(failure, "") << "after " << loads << " loads";
  EXPECT_EQ(mixed, 0u);
  EXPECT_GT(distinct, 1u);  // the loads did overlap saves
  EXPECT_TRUE(leftovers(dir.path()).empty());
}

// Error messages name the folder the user gave, not the handle the load read it through.
TEST(MapVersions, ErrorsNameTheMapFolder) {
  TempDir dir;
  const std::string m = dir.file("m");
  save_map(version(2), m);
  std::ofstream(fs::path(m) / "correspondences.csv", std::ios::app) << "x";
  const std::string msg = test::error_message([&] { load_map(m); });
  EXPECT_EQ(msg.rfind(m + "/correspondences.csv: ", 0), 0u) << msg;
  EXPECT_EQ(msg.find("/proc/"), std::string::npos) << msg;
}

}  // namespace
}  // namespace seqloc
