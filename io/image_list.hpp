#pragma once
// Lists of images: a folder in natural order (frame2 before frame10), or a text file
// with one path per line (relative paths are relative to the list's folder).
#include <string>
#include <vector>

namespace seqloc {

// true when a should come before b in natural order: runs of digits compare as numbers.
bool natural_less(const std::string& a, const std::string& b);

// Image files (.png .jpg .jpeg .bmp .tif .tiff .ppm .pgm .webp, any case) directly in
// `folder`, natural-sorted by file name. Throws seqloc::Error when the folder is missing,
// not a folder, or holds no images.
std::vector<std::string> list_images(const std::string& folder);

// One path per line; blank lines and lines starting with '#' skipped.
std::vector<std::string> read_image_list(const std::string& list_file);

// The extension of `path` in lower case, with its dot (".png"; "" when there is none).
std::string lower_extension(const std::string& path);

// A video file by its extension (.mp4 .avi .mkv .mov .webm .mpg .mpeg .m4v .wmv .mjpeg .mjpg
// .ogv, any case): the one list `build-map` drives and `localize` query streams both use.
bool is_video_file(const std::string& path);

// A folder -> list_images, a file -> read_image_list.
std::vector<std::string> resolve_images(const std::string& folder_or_list);

}  // namespace seqloc
