#pragma once
// Text descriptor files of the public lazy-graph matching code (online_place_recognition
// and image_sequence_localizer, Vysotska & Stachniss): one file per image.
//
// Format of one file (it is the text output of the OverFeat feature extractor, which
// those tools consume, e.g. "512 18 24" for its 10th layer on a 450x253 image):
//   line 1:  n h w      three integers:
//                         n = number of feature maps (channels),
//                         h = rows of each map (spatial y),
//                         w = columns of each map (spatial x);
//   then     n * h * w  numbers separated by whitespace (OverFeat writes them on one
//                       line), channel-major: value (f, y, x) is at index
//                       f * h * w + y * w + x.
// The matching code never uses the spatial structure: it reads the three numbers, then
// every value into one flat vector and compares vectors by cosine similarity. So one file
// is one Float descriptor row of n * h * w dimensions, in file order.
//
// Differences from that code, on purpose: the header must be alone on the first line;
// the value count must be exactly n * h * w (their reader loops until EOF and, on a file
// ending in whitespace as OverFeat's do, appends one spurious extra value); non-numbers,
// NaN and Inf are errors. Their folder listing takes every entry in plain lexicographic
// order (and assumes "." and ".." sort first); here a folder gives its regular,
// non-hidden files with the wanted extension in natural order (img2 before img10).
//
// The text matrix format of the same tools (their create_cost_matrix writes similarity
// scores this way; the reader loads it as the "cost matrix"):
//   line 1:  rows cols
//   then     rows * cols numbers, row-major (one row per line when written by them).
// The same tools also read a header-less variant, with rows and cols given from outside.
//
// Every error is a seqloc::Error "<file>: <problem>" naming the line and value.
#include <cstddef>
#include <string>
#include <vector>

#include "io/descriptor_matrix.hpp"
#include "io/npy.hpp"

namespace seqloc {

// One descriptor file: its header and its n * h * w values.
struct TextDescriptor {
  std::size_t maps = 0;  // n
  std::size_t rows = 0;  // h
  std::size_t cols = 0;  // w
  std::vector<float> values;
};

TextDescriptor read_text_descriptor(const std::string& path);

// One row per file, in the given order; every file must have the same number of values
// (the error names the first file that differs). An empty list is an error.
DescriptorMatrix read_text_descriptors(const std::vector<std::string>& files);

// The regular, non-hidden files of `folder` whose names end in `extension` ("" = any),
// as full paths in natural order of their names (seqloc::natural_less of
// io/image_list.hpp). Throws if the folder cannot be read.
std::vector<std::string> list_text_descriptor_files(const std::string& folder,
                                                    const std::string& extension = ".txt");

// read_text_descriptors(list_text_descriptor_files(folder, extension)); a folder without
// such files is an error.
DescriptorMatrix read_text_descriptor_folder(const std::string& folder,
                                             const std::string& extension = ".txt");

// Writes one descriptor file "n h w\n" + values (shortest round-trip decimal), atomically.
// `values` holds maps * rows * cols floats; use (dims, 1, 1) for a plain vector.
void write_text_descriptor(const std::string& path, const float* values, std::size_t maps,
                           std::size_t rows, std::size_t cols);

// "rows cols" header + values. NaN is refused, +-Inf too unless `allow_infinite`.
FloatMatrix read_text_matrix(const std::string& path, bool allow_infinite = false);
// The header-less variant: exactly rows * cols values.
FloatMatrix read_text_matrix_no_header(const std::string& path, std::size_t rows, std::size_t cols,
                                       bool allow_infinite = false);
// Writes "rows cols\n" and one line per row (shortest round-trip decimal), atomically.
void write_text_matrix(const std::string& path, const float* data, std::size_t rows,
                       std::size_t cols);

}  // namespace seqloc
