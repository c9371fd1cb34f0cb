#include "features/frame_links.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "io/error.hpp"

namespace seqloc {

FrameLinks::FrameLinks(const std::vector<std::uint32_t>& lengths) {
  for (std::uint32_t n : lengths) add_sequence(n);
}

void FrameLinks::add_sequence(std::size_t length, const char* where) {
  if (sequence_count() >= kMaxSequences)
    throw make_error(where, "a map holds at most 65535 sequences");
  const std::size_t total = frame_count() + length;
  if (total >= std::numeric_limits<FrameId>::max())
    throw make_error(where, "the map would exceed 2^32 - 2 frames");
  sequence_of_.insert(sequence_of_.end(), length, static_cast<std::uint16_t>(sequence_count()));
  offsets_.insert(offsets_.end(), length, offsets_.back());
  first_.push_back(static_cast<FrameId>(total));
}

std::vector<std::uint64_t> FrameLinks::link_keys() const {
  std::vector<std::uint64_t> keys;
  keys.reserve(pair_count());
  for (FrameId a = 0; a < frame_count(); ++a)
    for (FrameId b : corresponding(a))
      if (a < b) keys.push_back((std::uint64_t{a} << 32) | b);
  return keys;
}

void FrameLinks::set_links(std::vector<std::uint64_t> keys) {
  // A loaded map's pairs arrive sorted (they are written in this order).
  if (!std::is_sorted(keys.begin(), keys.end())) std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  if (keys.size() > std::numeric_limits<std::uint32_t>::max() / 2)
    throw Error("more than 2^31 correspondences");
  const std::size_t n = frame_count();
  std::vector<std::uint32_t> offsets(n + 1, 0);
  for (std::uint64_t k : keys) {
    ++offsets[(k >> 32) + 1];
    ++offsets[(k & 0xFFFFFFFFu) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) offsets[i + 1] += offsets[i];
  std::vector<FrameId> targets(offsets[n]);
  std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
  // Keys ascend by (low, high), so every row comes out ascending without a sort: frame x
  // first receives its smaller partners a (from keys (a, x), which all precede the keys
  // (x, .)) in ascending order of a, then its larger partners b from the keys (x, b), in
  // ascending order of b.
  for (std::uint64_t k : keys) {
    const auto a = static_cast<FrameId>(k >> 32), b = static_cast<FrameId>(k & 0xFFFFFFFFu);
    targets[fill[a]++] = b;
    targets[fill[b]++] = a;
  }
  offsets_ = std::move(offsets);
  targets_ = std::move(targets);
}

std::size_t FrameLinks::memory_bytes() const {
  return first_.capacity() * sizeof(FrameId) + sequence_of_.capacity() * sizeof(std::uint16_t) +
         offsets_.capacity() * sizeof(std::uint32_t) + targets_.capacity() * sizeof(FrameId);
}

}  // namespace seqloc
