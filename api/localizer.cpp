#include "seqloc/localizer.hpp"

#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>

#include "api/convert.hpp"
#include "engine/localizer.hpp"
#include "engine/query_stream.hpp"
#include "io/error.hpp"

namespace seqloc::api {

struct Localizer::Impl {
  Map map;
  Config config;
  std::unique_ptr<seqloc::Localizer> engine;
  DescriptorMatrix query;  // one row of the map's kind and size
  std::size_t words = 0;   // binary: 64-bit words a row

  Impl(const Map& m, const Config& c) : map(m), config(c) {
    const seqloc::Map& em = map.engine_map();
    engine = std::make_unique<seqloc::Localizer>(em, to_engine(config));
    const DescriptorSpec& spec = em.descriptor_spec();
    query = spec.kind == seqloc::DescriptorKind::Binary ? DescriptorMatrix::binary(1, spec.dims)
                                                        : DescriptorMatrix::floats(1, spec.dims);
    words = query.words_per_row();
  }

  Answer answer(const LocalizeResult& r) const {
    Answer a;
    a.query = r.query;
    a.cost = r.cost;
    a.confidence = r.confidence;
    a.lost = r.lost;
    a.relocalized = r.relocalized;
    a.evaluations = r.evaluations;
    if (r.matched) place(a, r.match);
    return a;
  }
  Answer answer(const PathEntry& e) const {
    Answer a;
    a.query = e.query;
    a.cost = e.cost;
    a.confidence = e.confidence;
    if (e.real) place(a, e.match);
    return a;
  }
  void place(Answer& a, FrameRef f) const {
    const Sequence& s = map.engine_map().sequence(f.sequence);
    a.state = State::Match;
    a.sequence = s.name();
    a.frame = f.frame;
    if (s.has_positions()) {
      const seqloc::Position p = s.position(f.frame);
      if (p.known()) a.position = Position{p.x, p.y};
    }
  }
  std::vector<Answer> answers(const std::vector<PathEntry>& path) const {
    std::vector<Answer> out;
    out.reserve(path.size());
    for (const PathEntry& e : path) out.push_back(answer(e));
    return out;
  }
  void want_binary(std::size_t bytes) const {
    if (!query.is_binary())
      throw Error("localizer: a binary code was given; the map's descriptors are " +
                  std::to_string(query.dims()) + " floats");
    if (bytes != words * 8)
      throw Error("localizer: a query code of " + std::to_string(bytes) +
                  " bytes; the map's codes are " + std::to_string(query.dims()) + " bits (" +
                  std::to_string(words * 8) + " bytes)");
  }
  Answer run_binary(const void* data) {
    std::uint64_t* row = query.mutable_code(0);
    std::memcpy(row, data, words * 8);
    if (query.dims() % 64 != 0 && (row[words - 1] >> (query.dims() % 64)) != 0)
      throw Error("localizer: the query code has bits set past bit " +
                  std::to_string(query.dims()) + " (padding must be zero)");
    return answer(engine->localize(query, 0));
  }
};

Localizer::Localizer(const Map& map, const Config& config)
    : impl_(std::make_unique<Impl>(map, config)) {}
Localizer::~Localizer() = default;
Localizer::Localizer(Localizer&&) noexcept = default;
Localizer& Localizer::operator=(Localizer&&) noexcept = default;

Localizer::Impl& Localizer::impl() const {
  if (!impl_) throw Error("localizer: empty (a moved-from localizer)");
  return *impl_;
}

Answer Localizer::localize_code(Span<std::uint8_t> packed) {
  Impl& m = impl();
  m.want_binary(packed.size);
  return m.run_binary(packed.data);
}

Answer Localizer::localize_words(Span<std::uint64_t> words) {
  Impl& m = impl();
  m.want_binary(words.size * 8);
  return m.run_binary(words.data);
}

Answer Localizer::localize(Span<float> v) {
  Impl& m = impl();
  if (m.query.is_binary())
    throw Error("localizer: a float vector was given; the map's descriptors are " +
                std::to_string(m.query.dims()) + "-bit binary codes");
  if (v.size != m.query.dims())
    throw Error("localizer: a query vector of " + std::to_string(v.size) +
                " floats; the map's are " + std::to_string(m.query.dims()));
  for (std::size_t i = 0; i < v.size; ++i)
    if (!std::isfinite(v.data[i]))
      throw Error("localizer: query value " + std::to_string(i) + " is NaN or infinite");
  std::memcpy(m.query.mutable_vec(0), v.data, v.size * sizeof(float));
  return m.answer(m.engine->localize(m.query, 0));
}

Answer Localizer::localize(const ImageView& image) {
  Impl& m = impl();
  if (!image.data || image.width <= 0 || image.height <= 0)
    throw Error("localizer: an empty image");
  if (image.channels != 1 && image.channels != 3 && image.channels != 4)
    throw Error("localizer: an image of " + std::to_string(image.channels) +
                " channels (expected 1, 3 or 4)");
  const std::size_t min_stride = static_cast<std::size_t>(image.width) * image.channels;
  const std::size_t stride = image.stride ? image.stride : min_stride;
  if (stride < min_stride)
    throw Error("localizer: image rows of " + std::to_string(stride) + " bytes are shorter than " +
                std::to_string(min_stride));
  const cv::Mat mat(image.height, image.width, CV_8UC(image.channels),
                    const_cast<std::uint8_t*>(image.data), stride);
  return m.answer(m.engine->localize(mat));
}

Answer Localizer::localize_file(const std::string& path) {
  Impl& m = impl();
  const cv::Mat img = read_frame_image(m.engine->queries(), path);
  return m.answer(m.engine->localize(img));
}

std::vector<Answer> Localizer::take_final_path() {
  Impl& m = impl();
  return m.answers(m.engine->take_final_path());
}
std::vector<Answer> Localizer::finish() {
  Impl& m = impl();
  return m.answers(m.engine->finish());
}
void Localizer::reset() { impl().engine->reset(); }
std::size_t Localizer::queries() const { return impl().engine->queries(); }
const Config& Localizer::config() const { return impl().config; }
const Map& Localizer::map() const { return impl().map; }

}  // namespace seqloc::api
