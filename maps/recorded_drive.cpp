#include "maps/recorded_drive.hpp"

#include <algorithm>
#include <cstring>
#include <mutex>

#include <opencv2/core/utility.hpp>

#include "io/error.hpp"

namespace seqloc {

namespace {

DescriptorMatrix empty_like(const DescriptorSpec& spec, std::size_t rows) {
  return spec.kind == DescriptorKind::Binary ? DescriptorMatrix::binary(rows, spec.dims)
                                             : DescriptorMatrix::floats(rows, spec.dims);
}

void copy_row(const DescriptorMatrix& src, std::size_t r, DescriptorMatrix& dst, std::size_t to) {
  if (src.is_binary())
    std::memcpy(dst.mutable_code(to), src.code(r), src.row_bytes());
  else
    std::memcpy(dst.mutable_vec(to), src.vec(r), src.row_bytes());
}

}  // namespace

DescribedRecording describe_recording(
    const Describer& describer, RecordedDrive& drive,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  const DescriptorSpec& spec = describer.spec();
  DescribedRecording out;
  std::vector<DescriptorMatrix> parts;
  std::vector<RecordedFrame> batch;
  std::size_t done = 0;
  std::mutex progress_mutex;
  // Batches of 64 frames described in parallel (each image independently, so the result
  // does not depend on the number of threads).
  auto flush = [&] {
    if (batch.empty()) return;
    DescriptorMatrix m = empty_like(spec, batch.size());
    std::vector<std::string> bad(batch.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(batch.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto k = static_cast<std::size_t>(i);
        try {
          if (batch[k].image.empty())
            bad[k] = batch[k].problem.empty() ? "cannot decode the image" : batch[k].problem;
          else
            describer.describe(batch[k].image, m, k);
        } catch (const cv::Exception& e) {
          bad[k] = std::string("cannot describe: ") + e.err;
        } catch (const std::exception& e) {
          bad[k] = e.what();
        }
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          ++done;
          progress(done, std::max(done, drive.size_hint()));
        }
      }
    });
    std::size_t good = 0;
    for (const auto& b : bad) good += b.empty();
    DescriptorMatrix g = empty_like(spec, good);
    std::size_t r = 0;
    for (std::size_t k = 0; k < batch.size(); ++k) {
      batch[k].image.release();
      if (!bad[k].empty()) {
        out.skipped.push_back({batch[k].index, batch[k].name, bad[k]});
        continue;
      }
      copy_row(m, k, g, r++);
      out.frames.push_back(std::move(batch[k]));
    }
    if (good > 0) parts.push_back(std::move(g));
    batch.clear();
  };
  RecordedFrame f;
  while (drive.next(f)) {
    batch.push_back(std::move(f));
    f = RecordedFrame{};
    if (batch.size() >= 64) flush();
  }
  flush();
  out.input_frames = drive.input_frames();
  out.descriptors = empty_like(spec, out.frames.size());
  std::size_t r = 0;
  for (const auto& p : parts)
    for (std::size_t i = 0; i < p.rows(); ++i) copy_row(p, i, out.descriptors, r++);
  return out;
}

}  // namespace seqloc
