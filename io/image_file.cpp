#include "io/image_file.hpp"

#include <cstring>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "io/error.hpp"
#include "io/file_input.hpp"

namespace seqloc {

namespace {
bool starts_with(const std::uint8_t* data, std::size_t size, const char* sig, std::size_t n) {
  return size >= n && std::memcmp(data, sig, n) == 0;
}
}  // namespace

std::string image_format(const std::uint8_t* data, std::size_t size) {
  if (starts_with(data, size, "\x89PNG\r\n\x1a\n", 8)) return "png";
  if (starts_with(data, size, "\xff\xd8\xff", 3)) return "jpeg";
  if (starts_with(data, size, "BM", 2) && size >= 14) return "bmp";
  if (size >= 3 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6' &&
      (data[2] == ' ' || data[2] == '\n' || data[2] == '\r' || data[2] == '\t' || data[2] == '#'))
    return "pnm";
  if (starts_with(data, size, "II*\0", 4) || starts_with(data, size, "MM\0*", 4)) return "tiff";
  if (size >= 12 && std::memcmp(data, "RIFF", 4) == 0 && std::memcmp(data + 8, "WEBP", 4) == 0)
    return "webp";
  return "";
}

const char* supported_image_formats() { return "PNG, JPEG, BMP, PNM, TIFF or WebP"; }

cv::Mat decode_image(const std::string& name, const std::uint8_t* data, std::size_t size) {
  if (size == 0) throw make_error(name, "cannot read image (empty file)");
  if (image_format(data, size).empty())
    throw make_error(name, std::string("cannot read image (its bytes are not ") +
                               supported_image_formats() +
                               ": corrupt, or a format seqloc does not read)");
  if (size > static_cast<std::size_t>(INT32_MAX)) throw make_error(name, "image over 2 GB");
  cv::Mat img;
  try {
    img = cv::imdecode(
        cv::Mat(1, static_cast<int>(size), CV_8U, const_cast<std::uint8_t*>(data)),
        cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    // OpenCV refuses images over its size limit (CV_IO_MAX_IMAGE_PIXELS) by throwing.
    throw make_error(name, "cannot decode the image (" + std::string(e.err) + ")");
  }
  if (img.empty()) throw make_error(name, "cannot read image (corrupt or truncated)");
  return img;
}

cv::Mat read_image_file(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw make_error(path, "no such file");
  const std::string bytes = read_regular_file(path, "image", std::size_t{1} << 30);
  return decode_image(path, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

}  // namespace seqloc
