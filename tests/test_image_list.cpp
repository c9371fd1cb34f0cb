#include <gtest/gtest.h>

#include <fstream>

#include "features/error.hpp"
#include "features/image_list.hpp"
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
