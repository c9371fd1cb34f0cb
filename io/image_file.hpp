#pragma once
// Image files and encoded image bytes, decoded in one place for every reader of outside
// images (query streams, map building, FAB-MAP training, compressed ROS messages).
//
// Only the formats of image datasets are decoded: PNG, JPEG, BMP, PNM (PBM/PGM/PPM), TIFF and
// WebP, recognised by their first bytes (not by the file name). OpenCV would also try
// OpenEXR, JPEG 2000, Radiance HDR, PFM, Sun raster and others; fuzzing this decoder found
// those paths allocating gigabytes from a 16 kB file (OpenEXR's header attributes) and
// aborting inside OpenJPEG, so bytes of any other format are refused with a message instead
// ("cannot read image (its bytes are not PNG, ...: corrupt, or a format seqloc does not read)").
#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace seqloc {

// The format of encoded image bytes by their signature: "png", "jpeg", "bmp", "pnm", "tiff",
// "webp", or "" when they are none of those (or too short to tell).
std::string image_format(const std::uint8_t* data, std::size_t size);

// The formats image_format() recognises, for messages: "PNG, JPEG, BMP, PNM, TIFF or WebP".
const char* supported_image_formats();

// Decodes encoded image bytes unchanged (depth and channels as stored). Throws seqloc::Error
// "<name>: ..." for bytes of another format, a corrupt or truncated image, or one over
// OpenCV's size limit (CV_IO_MAX_IMAGE_PIXELS).
cv::Mat decode_image(const std::string& name, const std::uint8_t* data, std::size_t size);

// Reads and decodes an image file (a regular file of at most 1 GB: a FIFO or device is
// refused before it is opened for reading); throws seqloc::Error "<path>: ...", with
// "no such file" for a path that does not exist.
cv::Mat read_image_file(const std::string& path);

}  // namespace seqloc
