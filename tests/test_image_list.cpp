#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "engine/query_stream.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "maps/build.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(ImageList, NaturalOrderComparesNumbersByValue) {
  EXPECT_TRUE(natural_less("frame2.png", "frame10.png"));
  EXPECT_FALSE(natural_less("frame10.png", "frame2.png"));
  EXPECT_TRUE(natural_less("a9b", "a10a"));
  EXPECT_TRUE(natural_less("img-00010.png", "img-00020.png"));
  EXPECT_TRUE(natural_less("x1", "x01"));  // same value: fewer leading zeros first
  EXPECT_FALSE(natural_less("same", "same"));
  EXPECT_TRUE(natural_less("abc", "abcd"));
  EXPECT_TRUE(natural_less("99999999999999999999998", "99999999999999999999999"));
}

TEST(ImageList, ListsImagesOfAFolderInNaturalOrder) {
  test::TempDir dir;
  for (const char* n : {"frame10.png", "frame2.PNG", "frame1.jpg", "notes.txt"})
    std::ofstream(dir.file(n)) << "x";
  const auto list = list_images(dir.path().string());
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0], dir.file("frame1.jpg"));
  EXPECT_EQ(list[1], dir.file("frame2.PNG"));
  EXPECT_EQ(list[2], dir.file("frame10.png"));
  EXPECT_EQ(resolve_images(dir.path().string()), list);
}

TEST(ImageList, ReadsListFilesRelativeToTheirFolder) {
  test::TempDir dir;
  std::ofstream(dir.file("list.txt")) << "# drive 1\nb.png\n\n/abs/a.png\r\n";
  const auto list = read_image_list(dir.file("list.txt"));
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0], dir.file("b.png"));
  EXPECT_EQ(list[1], "/abs/a.png");
}

TEST(ImageList, MissingOrEmptyInputsAreErrors) {
  test::TempDir dir;
  EXPECT_THROW(list_images(dir.file("nope")), Error);
  EXPECT_THROW(list_images(dir.path().string()), Error);  // no images in it
  std::ofstream(dir.file("empty.txt")) << "\n# nothing\n";
  EXPECT_THROW(read_image_list(dir.file("empty.txt")), Error);
  EXPECT_THROW(resolve_images(dir.file("nope")), Error);
}

}  // namespace
}  // namespace seqloc

// build-map's drives and localize's query streams took videos by two extension lists that
// disagreed: a .wmv drive was a video to build-map and an image list to localize.
TEST(VideoFiles, OneListForDrivesAndQueryStreams) {
  for (const char* v : {"a.mp4", "b/c.WMV", "d.ogv", "e.MJPEG", "f.mkv", "g.m4v"})
    EXPECT_TRUE(seqloc::is_video_file(v)) << v;
  for (const char* n : {"list.txt", "x.png", "video", "mp4", "q.npy"})
    EXPECT_FALSE(seqloc::is_video_file(n)) << n;
  seqloc::test::TempDir d;
  for (const char* name : {"clip.wmv", "clip.ogv", "clip.mjpg"}) {
    const std::string p = d.file(name);
    std::ofstream(p) << "not a video\n";
    EXPECT_EQ(seqloc::drive_input_kind(p), "video") << name;
    const std::string msg = seqloc::test::error_message([&] {
      std::istringstream in;
      seqloc::open_query_stream(p, in);
    });
    EXPECT_EQ(msg, p + ": cannot open video (unsupported or corrupt)");
  }
}
