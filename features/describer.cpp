#include "features/describer.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <sstream>

#include <opencv2/core/utility.hpp>

#include "io/error.hpp"
#include "io/frame_source.hpp"
#include "io/image_file.hpp"

namespace seqloc {

namespace {

void copy_bits(const std::uint64_t* src, std::size_t nbits, std::uint64_t* dst,
               std::size_t offset) {
  if (offset % 64 == 0) {
    const std::size_t w0 = offset / 64;
    const std::size_t full = nbits / 64;
    for (std::size_t w = 0; w < full; ++w) dst[w0 + w] = src[w];
    if (nbits % 64) {
      const std::uint64_t mask = (std::uint64_t{1} << (nbits % 64)) - 1;
      dst[w0 + full] = (dst[w0 + full] & ~mask) | (src[full] & mask);
    }
    return;
  }
  for (std::size_t b = 0; b < nbits; ++b) {
    const std::size_t t = offset + b;
    const std::uint64_t bit = (src[b / 64] >> (b % 64)) & 1u;
    dst[t / 64] = (dst[t / 64] & ~(std::uint64_t{1} << (t % 64))) | (bit << (t % 64));
  }
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> DescriptorSpec::fields() const {
  std::vector<std::pair<std::string, std::string>> f;
  f.emplace_back("kind", to_string(kind));
  f.emplace_back("dims", std::to_string(dims));
  f.emplace_back("method", method);
  f.emplace_back("channels", join(channels, " "));
  if (method == "ldb") {
    f.emplace_back("ldb_selection", ldb_selection);
    f.emplace_back("ldb_fingerprint", hex64(ldb_fingerprint));
  }
  if (method == "thumbnail") {
    f.emplace_back("thumbnail_width", std::to_string(thumbnail.width));
    f.emplace_back("thumbnail_height", std::to_string(thumbnail.height));
    f.emplace_back("thumbnail_patch", std::to_string(thumbnail.patch));
    f.emplace_back("thumbnail_unit_norm", thumbnail.unit_norm ? "true" : "false");
  }
  f.emplace_back("group", std::to_string(group));
  return f;
}

std::string DescriptorSpec::summary() const {
  std::ostringstream s;
  s << method << " " << dims << (kind == DescriptorKind::Binary ? " bits" : " floats");
  if (method == "ldb") s << " (selection " << ldb_selection << ")";
  if (method == "thumbnail")
    s << " (" << thumbnail.width << "x" << thumbnail.height << ", patch " << thumbnail.patch
      << (thumbnail.unit_norm ? ", unit norm" : "") << ")";
  if (!channels.empty()) s << ", channels " << join(channels, " + ");
  s << ", group " << group;
  return s.str();
}

std::string DescriptorSpec::mismatch(const DescriptorSpec& other) const {
  const auto a = fields();
  const auto b = other.fields();
  for (const auto& [key, value] : a) {
    std::string theirs = "(absent)";
    for (const auto& kv : b)
      if (kv.first == key) theirs = kv.second;
    if (theirs != value) return key + " differs: " + value + " vs " + theirs;
  }
  for (const auto& kv : b) {
    bool found = false;
    for (const auto& mine : a) found = found || mine.first == kv.first;
    if (!found) return kv.first + " differs: (absent) vs " + kv.second;
  }
  return {};
}

Describer::Describer(DescriptorConfig config)
    : config_(std::move(config)), ldb_(config_.ldb_selection) {
  if (config_.method != "ldb" && config_.method != "thumbnail")
    throw Error("descriptor method '" + config_.method + "' is unknown (ldb or thumbnail)");
  if (config_.channels.empty()) throw Error("descriptor needs at least one channel");
  if (config_.group < 1) throw Error("descriptor group must be at least 1");
  const auto& t = config_.thumbnail;
  if (config_.method == "thumbnail" && (t.width < 1 || t.height < 1 || t.patch < 1))
    throw Error("thumbnail width, height and patch must be at least 1");
}

DescriptorKind Describer::kind() const {
  return config_.method == "ldb" ? DescriptorKind::Binary : DescriptorKind::Float;
}

std::size_t Describer::dims() const {
  const std::size_t per_channel =
      config_.method == "ldb"
          ? ldb_.bits()
          : static_cast<std::size_t>(config_.thumbnail.width) * config_.thumbnail.height;
  return per_channel * config_.channels.size();
}

DescriptorSpec Describer::spec() const {
  DescriptorSpec s;
  s.kind = kind();
  s.dims = dims();
  s.method = config_.method;
  for (const auto& c : config_.channels) s.channels.push_back(c.name());
  if (config_.method == "ldb") {
    s.ldb_selection = config_.ldb_selection.name;
    s.ldb_fingerprint = config_.ldb_selection.fingerprint();
  } else {
    s.thumbnail = config_.thumbnail;
  }
  s.group = config_.group;
  return s;
}

void Describer::describe(const cv::Mat& image, DescriptorMatrix& out, std::size_t row) const {
  if (out.kind() != kind() || out.dims() != dims())
    throw Error("describer: output matrix has the wrong kind or dimension");
  if (image.empty()) throw Error("image is empty");
  if (kind() == DescriptorKind::Binary) {
    std::uint64_t* dst = out.mutable_code(row);
    std::vector<std::uint64_t> part(ldb_.words());
    for (std::size_t c = 0; c < config_.channels.size(); ++c) {
      const cv::Mat channel = make_channel(image, config_.channels[c]);
      ldb_.describe(channel, part.data());
      copy_bits(part.data(), ldb_.bits(), dst, c * ldb_.bits());
    }
    return;
  }
  const auto& t = config_.thumbnail;
  float* dst = out.mutable_vec(row);
  const std::size_t per = static_cast<std::size_t>(t.width) * t.height;
  for (std::size_t c = 0; c < config_.channels.size(); ++c) {
    const cv::Mat channel = make_channel(image, config_.channels[c]);
    cv::Mat small = resize_bilinear(channel, cv::Size(t.width, t.height));
    cv::Mat norm = patch_normalise(small, t.patch);
    for (int y = 0; y < norm.rows; ++y) {
      const float* p = norm.ptr<float>(y);
      std::copy(p, p + norm.cols, dst + c * per + static_cast<std::size_t>(y) * t.width);
    }
  }
  if (t.unit_norm) {
    double ss = 0;
    for (std::size_t k = 0; k < dims(); ++k) ss += static_cast<double>(dst[k]) * dst[k];
    if (ss > 0) {
      const float inv = static_cast<float>(1.0 / std::sqrt(ss));
      for (std::size_t k = 0; k < dims(); ++k) dst[k] *= inv;
    }
  }
}

DescriptorMatrix Describer::describe(const cv::Mat& image) const {
  DescriptorMatrix m = kind() == DescriptorKind::Binary ? DescriptorMatrix::binary(1, dims())
                                                        : DescriptorMatrix::floats(1, dims());
  describe(image, m, 0);
  return m;
}

DescriptorMatrix Describer::group(const DescriptorMatrix& per_image) const {
  if (config_.group == 1) return per_image.clone();
  return group_frames(per_image, static_cast<std::size_t>(config_.group),
                      config_.method != "thumbnail" || config_.thumbnail.unit_norm);
}

DescribedFrames describe_frames(const Describer& describer, FrameSource& source,
                                const std::function<void(std::size_t, std::size_t)>& progress) {
  const auto empty_like = [&](std::size_t rows) {
    return describer.kind() == DescriptorKind::Binary
               ? DescriptorMatrix::binary(rows, describer.dims())
               : DescriptorMatrix::floats(rows, describer.dims());
  };
  const std::size_t hint = source.size_hint() > 0 ? source.size_hint() : source.estimated_frames();
  DescribedFrames out;
  std::vector<DescriptorMatrix> parts;
  std::vector<QueryFrame> batch;
  std::size_t done = 0;
  std::mutex progress_mutex;
  while (source.next_batch(batch, kDescribeBatch) > 0) {
    const std::size_t n = batch.size();
    DescriptorMatrix m = empty_like(n);
    std::vector<std::string> problems(n);
    cv::parallel_for_(cv::Range(0, static_cast<int>(n)), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const auto k = static_cast<std::size_t>(i);
        QueryFrame& f = batch[k];
        std::string what;
        if (!f.problem.empty())
          what = f.problem;
        else if (f.image.empty())
          what = "cannot decode the frame";
        else
          try {
            describer.describe(f.image, m, k);
          } catch (const std::exception& e) {
            what = e.what();
          }
        // "<name>: <problem>" from the reader: the list names the frame itself.
        const std::string prefix = f.name + ": ";
        if (what.compare(0, prefix.size(), prefix) == 0) what.erase(0, prefix.size());
        problems[k] = std::move(what);
        f.image.release();
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          ++done;
          progress(done, std::max(done, hint));
        }
      }
    });
    std::size_t good = 0;
    for (const auto& p : problems) good += p.empty();
    DescriptorMatrix g = empty_like(good);
    std::size_t r = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (!problems[k].empty()) {
        out.skipped.push_back({batch[k].source_index, batch[k].name, problems[k]});
        continue;
      }
      std::memcpy(
          g.is_binary() ? static_cast<void*>(g.mutable_code(r))
                        : static_cast<void*>(g.mutable_vec(r)),
          m.is_binary() ? static_cast<const void*>(m.code(k)) : static_cast<const void*>(m.vec(k)),
          m.row_bytes());
      ++r;
      out.kept.push_back(batch[k].source_index);
    }
    out.frames += n;
    if (good > 0) parts.push_back(std::move(g));
  }
  if (parts.size() == 1) {
    out.descriptors = std::move(parts[0]);
    return out;
  }
  out.descriptors = empty_like(out.kept.size());
  std::size_t r = 0;
  for (const auto& p : parts)
    for (std::size_t i = 0; i < p.rows(); ++i, ++r)
      std::memcpy(
          p.is_binary() ? static_cast<void*>(out.descriptors.mutable_code(r))
                        : static_cast<void*>(out.descriptors.mutable_vec(r)),
          p.is_binary() ? static_cast<const void*>(p.code(i)) : static_cast<const void*>(p.vec(i)),
          p.row_bytes());
  return out;
}

DescribedImages describe_images(const Describer& describer, const std::vector<std::string>& paths,
                                const DescribeOptions& options) {
  const std::size_t n = paths.size();
  if (n == 0) throw Error("no images to describe");
  const std::unique_ptr<FrameSource> source = open_image_files(paths);
  DescribedFrames got = describe_frames(describer, *source, options.progress);
  std::vector<BadImage>& bad = got.skipped;
  if (!bad.empty() && !options.skip_unreadable) {
    std::string msg =
        std::to_string(bad.size()) + " of " + std::to_string(n) + " images could not be described:";
    for (std::size_t k = 0; k < bad.size() && k < 20; ++k)
      msg += "\n  " + bad[k].path + ": " + bad[k].problem;
    if (bad.size() > 20) msg += "\n  ... and " + std::to_string(bad.size() - 20) + " more";
    throw Error(msg);
  }
  if (bad.size() == n) throw Error("none of the " + std::to_string(n) + " images could be read");
  DescribedImages out;
  out.descriptors = std::move(got.descriptors);
  out.kept = std::move(got.kept);
  out.skipped = std::move(bad);
  return out;
}

DescriptorMatrix group_frames(const DescriptorMatrix& rows, std::size_t n, bool renormalise) {
  if (n == 0) throw Error("group size must be at least 1");
  if (rows.empty()) throw Error("no descriptors to group");
  const std::size_t groups = (rows.rows() + n - 1) / n;
  const std::size_t dims = rows.dims();
  if (rows.is_binary()) {
    DescriptorMatrix out = DescriptorMatrix::binary(groups, dims);
    std::vector<std::size_t> count(dims);
    for (std::size_t g = 0; g < groups; ++g) {
      const std::size_t first = g * n;
      const std::size_t size = std::min(n, rows.rows() - first);
      std::fill(count.begin(), count.end(), 0);
      for (std::size_t r = first; r < first + size; ++r) {
        const std::uint64_t* c = rows.code(r);
        for (std::size_t b = 0; b < dims; ++b) count[b] += (c[b / 64] >> (b % 64)) & 1u;
      }
      const std::uint64_t* first_code = rows.code(first);
      std::uint64_t* dst = out.mutable_code(g);
      for (std::size_t b = 0; b < dims; ++b) {
        bool bit;
        if (2 * count[b] == size)
          bit = (first_code[b / 64] >> (b % 64)) & 1u;
        else
          bit = 2 * count[b] > size;
        dst[b / 64] |= static_cast<std::uint64_t>(bit) << (b % 64);
      }
    }
    return out;
  }
  DescriptorMatrix out = DescriptorMatrix::floats(groups, dims);
  std::vector<double> sum(dims);
  for (std::size_t g = 0; g < groups; ++g) {
    const std::size_t first = g * n;
    const std::size_t size = std::min(n, rows.rows() - first);
    std::fill(sum.begin(), sum.end(), 0.0);
    for (std::size_t r = first; r < first + size; ++r) {
      const float* v = rows.vec(r);
      for (std::size_t k = 0; k < dims; ++k) sum[k] += v[k];
    }
    double scale = 1.0 / static_cast<double>(size);
    if (renormalise) {
      double ss = 0;
      for (double s : sum) ss += s * s;
      scale = ss > 0 ? 1.0 / std::sqrt(ss) : 0.0;
    }
    float* dst = out.mutable_vec(g);
    for (std::size_t k = 0; k < dims; ++k) dst[k] = static_cast<float>(sum[k] * scale);
  }
  return out;
}

DescriptorMatrix stack_descriptors(const std::vector<const DescriptorMatrix*>& parts) {
  if (parts.empty()) throw Error("nothing to stack");
  const DescriptorKind kind = parts[0]->kind();
  const std::size_t rows = parts[0]->rows();
  std::size_t dims = 0;
  for (const auto* p : parts) {
    if (p->kind() != kind) throw Error("cannot stack binary codes with float vectors");
    if (p->rows() != rows) throw Error("cannot stack descriptors with different row counts");
    dims += p->dims();
  }
  DescriptorMatrix out = kind == DescriptorKind::Binary ? DescriptorMatrix::binary(rows, dims)
                                                        : DescriptorMatrix::floats(rows, dims);
  for (std::size_t r = 0; r < rows; ++r) {
    std::size_t offset = 0;
    for (const auto* p : parts) {
      if (kind == DescriptorKind::Binary) {
        copy_bits(p->code(r), p->dims(), out.mutable_code(r), offset);
      } else {
        std::copy(p->vec(r), p->vec(r) + p->dims(), out.mutable_vec(r) + offset);
      }
      offset += p->dims();
    }
  }
  return out;
}

}  // namespace seqloc
