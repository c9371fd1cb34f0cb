#include "io/image_list.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>

#include "io/error.hpp"
#include "io/file_input.hpp"

namespace fs = std::filesystem;

namespace seqloc {

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      // Compare numbers by value without overflow: strip leading zeros, then length.
      std::size_t si = i, sj = j;
      while (si + 1 < ei && a[si] == '0') ++si;
      while (sj + 1 < ej && b[sj] == '0') ++sj;
      if (ei - si != ej - sj) return ei - si < ej - sj;
      const int c = a.compare(si, ei - si, b, sj, ej - sj);
      if (c != 0) return c < 0;
      if (ei - i != ej - j) return ei - i < ej - j;  // fewer leading zeros first
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

namespace {
bool is_image_name(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const char* kExt[] = {".png",  ".jpg", ".jpeg", ".bmp", ".tif",
                               ".tiff", ".ppm", ".pgm",  ".webp"};
  return std::any_of(std::begin(kExt), std::end(kExt), [&](const char* e) { return ext == e; });
}
}  // namespace

std::vector<std::string> list_images(const std::string& folder) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) throw make_error(folder, "no such folder");
  if (!fs::is_directory(folder, ec)) throw make_error(folder, "not a folder");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.is_regular_file(ec) && is_image_name(entry.path()))
      names.push_back(entry.path().filename().string());
  }
  if (ec) throw make_error(folder, "cannot list folder: " + ec.message());
  if (names.empty()) throw make_error(folder, "folder holds no images");
  std::sort(names.begin(), names.end(), natural_less);
  std::vector<std::string> paths;
  paths.reserve(names.size());
  for (const auto& n : names) paths.push_back((fs::path(folder) / n).string());
  return paths;
}

std::vector<std::string> read_image_list(const std::string& list_file) {
  require_regular_file(list_file);
  std::ifstream in(list_file);
  if (!in) throw make_error(list_file, "cannot open image list");
  const fs::path base = fs::path(list_file).parent_path();
  std::vector<std::string> paths;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
      line.pop_back();
    std::size_t s = line.find_first_not_of(" \t");
    if (s == std::string::npos || line[s] == '#') continue;
    fs::path p(line.substr(s));
    paths.push_back(p.is_absolute() ? p.string() : (base / p).string());
  }
  if (paths.empty()) throw make_error(list_file, "image list is empty");
  return paths;
}

std::vector<std::string> resolve_images(const std::string& folder_or_list) {
  std::error_code ec;
  if (fs::is_directory(folder_or_list, ec)) return list_images(folder_or_list);
  if (fs::is_regular_file(folder_or_list, ec)) return read_image_list(folder_or_list);
  throw make_error(folder_or_list, "no such folder or image list");
}

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

bool is_video_file(const std::string& path) {
  const std::string e = lower_extension(path);
  static const char* const kVideo[] = {".mp4",  ".avi",  ".mkv",   ".mov",  ".webm", ".mpg",
                                       ".mpeg", ".m4v",  ".wmv",   ".mjpeg", ".mjpg", ".ogv"};
  return std::any_of(std::begin(kVideo), std::end(kVideo), [&](const char* x) { return e == x; });
}

}  // namespace seqloc
