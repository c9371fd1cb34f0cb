#pragma once
// seqloc public API: the Localizer. Made from a Map and a Config; one call per query frame
// (a descriptor or an image) gives an Answer. Movable, resettable (a new stream on the
// same map), and it never prints or exits: bad input is a seqloc::Error.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "seqloc/config.hpp"
#include "seqloc/map.hpp"

namespace seqloc::api {

// A read-only view of contiguous values (C++17 has no std::span).
template <typename T>
struct Span {
  const T* data = nullptr;
  std::size_t size = 0;
  Span() = default;
  Span(const T* d, std::size_t n) : data(d), size(n) {}
  template <typename C, typename = decltype(std::declval<const C&>().data())>
  Span(const C& c) : data(c.data()), size(c.size()) {}  // NOLINT: vector, array
};

// Pixels in memory: 8-bit, 1 channel (grey) or 3 (BGR, OpenCV's order), rows `stride`
// bytes apart (0 = width * channels). Not copied.
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 1;
  std::size_t stride = 0;
};

enum class State { Match, NoMatch };

// What the Localizer says about one query (the results CSV's row).
struct Answer {
  std::size_t query = 0;       // 0-based index in the stream
  State state = State::NoMatch;
  std::string sequence;        // the map sequence's name; empty when NoMatch
  std::int64_t frame = -1;     // 0-based frame within it; -1 when NoMatch
  float cost = 0;              // node cost of the head (after normalisation)
  // In [0, 1]: how sure the answer (the match, or "no match") is right; empty only for
  // entries that have none.
  std::optional<float> confidence;
  std::optional<Position> position;  // where the matched frame was taken, when known
  bool lost = false;
  bool relocalized = false;
  std::size_t evaluations = 0;  // cost evaluations for this query (0 in the final path)
  bool matched() const { return state == State::Match; }
};

class Localizer {
 public:
  // The config's descriptor must be the map's (else a seqloc::Error naming the field).
  Localizer(const Map& map, const Config& config);
  ~Localizer();
  Localizer(Localizer&&) noexcept;
  Localizer& operator=(Localizer&&) noexcept;
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // One binary code as packed bytes (8 * ceil(bits / 64) of them, the .npy layout).
  Answer localize_code(Span<std::uint8_t> packed);
  // One binary code as 64-bit words (ceil(bits / 64)), bit k in word k/64 at bit k%64.
  Answer localize_words(Span<std::uint64_t> words);
  // One float vector (the map's size).
  Answer localize(Span<float> vector);
  // One image (described with the config's descriptor).
  Answer localize(const ImageView& image);
  // One image file, read as `seqloc localize` reads it (a missing or corrupt file is an error).
  Answer localize_file(const std::string& path);

  // Final-path entries that can no longer change since the last call (later queries may
  // revise earlier answers; these are the revised ones).
  std::vector<Answer> take_final_path();
  // End of the stream: the rest of the final path. The next query starts a new path (query
  // numbers go on; reset() starts again from query 0).
  std::vector<Answer> finish();
  // Forget the stream (hypotheses, history, query count); the map and index are kept.
  void reset();

  std::size_t queries() const;
  const Config& config() const;
  const Map& map() const;

 private:
  struct Impl;
  Impl& impl() const;
  std::unique_ptr<Impl> impl_;
};

}  // namespace seqloc::api
