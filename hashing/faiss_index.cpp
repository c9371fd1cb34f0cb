#include "hashing/faiss_index.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include <faiss/AutoTune.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVF.h>
#include <faiss/IndexPreTransform.h>
#include <faiss/impl/AuxIndexStructures.h>
#include <faiss/impl/FaissException.h>
#include <faiss/impl/io.h>
#include <faiss/index_factory.h>
#include <faiss/index_io.h>

#include "hashing/index_spec.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

Error spec_error(const std::string& text, const std::string& what) {
  return Error("candidate index '" + text + "': " + what);
}

// The innermost index of a pre-transform chain (PCA / random rotation in front).
faiss::Index* core_of(faiss::Index* index) {
  while (auto* pre = dynamic_cast<faiss::IndexPreTransform*>(index)) index = pre->index;
  return index;
}

// Counts the bytes FAISS would write for an index: its size in memory without a copy.
struct CountingWriter : faiss::IOWriter {
  std::size_t bytes = 0;
  size_t operator()(const void*, size_t size, size_t nitems) override {
    bytes += size * nitems;
    return nitems;
  }
};

// One OpenMP thread while FAISS runs (restored after): see the header.
class OneThread {
 public:
  OneThread() : saved_(omp_get_max_threads()) { omp_set_num_threads(1); }
  ~OneThread() { omp_set_num_threads(saved_); }
  OneThread(const OneThread&) = delete;
  OneThread& operator=(const OneThread&) = delete;

 private:
  int saved_;
};

void normalise(float* v, std::size_t dims) {
  double n = 0;
  for (std::size_t d = 0; d < dims; ++d) n += double(v[d]) * v[d];
  if (n <= 0) return;
  const float s = static_cast<float>(1.0 / std::sqrt(n));
  for (std::size_t d = 0; d < dims; ++d) v[d] *= s;
}

}  // namespace

FaissParams parse_faiss_spec(const std::string& text) {
  const std::string prefix = "faiss:";
  if (text.compare(0, prefix.size(), prefix) != 0 || text.size() == prefix.size())
    throw spec_error(text,
                     "faiss needs a FAISS factory string after 'faiss:' (e.g. faiss:HNSW32, "
                     "faiss:IVF1024,Flat, faiss:IVF4096,PQ64)");
  FaissParams p;
  std::string factory, params;
  std::istringstream in(text.substr(prefix.size()));
  std::string token;
  while (std::getline(in, token, ',')) {
    if (token.empty()) throw spec_error(text, "an empty part (two commas, or one at the end)");
    if (token.find('=') == std::string::npos) {
      if (!params.empty())
        throw spec_error(text, "FAISS factory part '" + token +
                                   "' after the parameters (write the factory string first)");
      factory += (factory.empty() ? "" : ",") + token;
    } else {
      params += (params.empty() ? "" : ",") + token;
    }
  }
  if (!text.empty() && text.back() == ',')
    throw spec_error(text, "an empty part (two commas, or one at the end)");
  if (factory.empty()) throw spec_error(text, "no FAISS factory string before the parameters");
  p.factory = factory;
  if (!params.empty()) {
    // The generic key=value parser, for its checks and messages; errors name the whole string.
    IndexSpec spec;
    const std::string inner = "faiss:" + params;
    try {
      spec = parse_index_spec(inner);
    } catch (const Error& e) {
      const std::string said = e.what(), head = "candidate index '" + inner + "': ";
      throw spec_error(text, said.compare(0, head.size(), head) == 0 ? said.substr(head.size()) : said);
    }
    spec.text = text;
    spec.allow_only({"ef", "efc", "nprobe", "train", "rerank", "scan"});
    p.ef = static_cast<std::uint32_t>(spec.get("ef", p.ef, 1, 1u << 16));
    p.efc = static_cast<std::uint32_t>(spec.get("efc", p.efc, 1, 1u << 16));
    p.nprobe = static_cast<std::uint32_t>(spec.get("nprobe", p.nprobe, 1, 1u << 20));
    p.rerank = static_cast<std::uint32_t>(spec.get("rerank", p.rerank, 1, 64));
    p.train = spec.get("train", p.train, 1, std::uint64_t{1} << 32);
    p.scan = spec.get("scan", p.scan, 0, ~std::uint64_t{0});
  }
  return p;
}

FaissIndex::FaissIndex(FaissParams params, FloatMetric metric)
    : params_(std::move(params)), metric_(metric), scan_(metric) {
  first_.push_back(0);
  // The factory string is checked now (on a small dimension), not at the first search.
  (void)make_index();
}

FaissIndex::~FaissIndex() = default;

std::string FaissIndex::name() const {
  return "faiss:" + params_.factory + ",ef=" + std::to_string(params_.ef) +
         ",efc=" + std::to_string(params_.efc) + ",nprobe=" + std::to_string(params_.nprobe) +
         ",train=" + std::to_string(params_.train) + ",rerank=" + std::to_string(params_.rerank) +
         ",scan=" + std::to_string(params_.scan);
}

std::unique_ptr<faiss::Index> FaissIndex::make_index() const {
  const faiss::MetricType metric = metric_ == FloatMetric::Cosine ? faiss::METRIC_INNER_PRODUCT
                                   : metric_ == FloatMetric::L1   ? faiss::METRIC_L1
                                                                  : faiss::METRIC_L2;
  // Before the map is known the string is tried on 20160 = 2^6 3^2 5 7 dimensions, which
  // most PQ / SQ sizes divide (one that does not divide the map's dimension is reported at
  // build time); FAISS allocates nothing of that size before training.
  const int d = dims_ > 0 ? static_cast<int>(dims_) : 20160;
  std::unique_ptr<faiss::Index> index;
  try {
    index.reset(faiss::index_factory(d, params_.factory.c_str(), metric));
  } catch (const faiss::FaissException& e) {
    std::string why = e.what();
    const auto at = why.find("Error: '");
    if (at != std::string::npos) why = why.substr(at);
    throw Error("candidate index 'faiss:" + params_.factory + "': FAISS refuses the factory string" +
                (dims_ > 0 ? " for " + std::to_string(dims_) + "-d vectors" : std::string()) +
                ": " + why);
  }
  if (auto* hnsw = dynamic_cast<faiss::IndexHNSW*>(core_of(index.get())))
    hnsw->hnsw.efConstruction = static_cast<int>(params_.efc);
  return index;
}

void FaissIndex::add_sequence(const DescriptorMatrix& d) {
  if (d.is_binary())
    throw Error("faiss index: it indexes float vectors, the map holds binary " +
                std::to_string(d.dims()) + "-bit codes (use exact or lsh for binary codes)");
  if (!sequences_.empty() && d.dims() != dims_)
    throw Error("faiss index: sequence of float " + std::to_string(d.dims()) +
                " does not match the index's float " + std::to_string(dims_));
  dims_ = d.dims();
  sequences_.push_back(&d);
  frames_ += d.rows();
  first_.push_back(frames_);
  scan_.add_sequence(d);
  index_.reset();
}

FrameRef FaissIndex::frame_of(std::int64_t id) const {
  const auto t = static_cast<std::size_t>(
      std::upper_bound(first_.begin(), first_.end(), static_cast<std::size_t>(id)) -
      first_.begin() - 1);
  return FrameRef{static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(id - first_[t])};
}

// Rows [first, first + count) of the map by global id, contiguous (normalised for cosine).
void FaissIndex::copy_rows(std::size_t first, std::size_t count, std::vector<float>& out) const {
  out.resize(count * dims_);
  for (std::size_t i = 0; i < count; ++i) {
    const FrameRef f = frame_of(static_cast<std::int64_t>(first + i));
    float* dst = out.data() + i * dims_;
    sequences_[f.sequence]->row_floats(f.frame, dst);
    if (metric_ == FloatMetric::Cosine) normalise(dst, dims_);
  }
}

void FaissIndex::build() const {
  if (index_ || frames_ <= params_.scan) return;
  const OneThread one;
  std::unique_ptr<faiss::Index> index = make_index();
  std::vector<float> buffer;
  try {
    if (!index->is_trained) {
      // An even sample of the map (every step-th frame): the same vectors in every run.
      // At least the 39 vectors a list FAISS asks for (it prints a warning otherwise).
      std::size_t want = params_.train;
      if (auto* ivf = dynamic_cast<faiss::IndexIVF*>(core_of(index.get())))
        want = std::max<std::size_t>(want, 39 * ivf->nlist);
      const std::size_t n = std::min<std::size_t>(frames_, want);
      std::vector<float> sample(n * dims_), one_row;
      for (std::size_t i = 0; i < n; ++i) {
        copy_rows(i * frames_ / n, 1, one_row);
        std::memcpy(sample.data() + i * dims_, one_row.data(), dims_ * sizeof(float));
      }
      index->train(static_cast<faiss::Index::idx_t>(n), sample.data());
    }
    constexpr std::size_t kChunk = 16384;
    for (std::size_t at = 0; at < frames_; at += kChunk) {
      const std::size_t n = std::min(kChunk, frames_ - at);
      copy_rows(at, n, buffer);
      index->add(static_cast<faiss::Index::idx_t>(n), buffer.data());
    }
  } catch (const faiss::FaissException& e) {
    throw Error("candidate index '" + name() + "': FAISS could not build it on " +
                std::to_string(frames_) + " vectors of " + std::to_string(dims_) +
                " dims: " + e.what());
  }
  CountingWriter count;
  faiss::write_index(index.get(), &count);
  index_bytes_ = count.bytes;
  index_ = std::move(index);
}

std::size_t FaissIndex::memory_bytes() const {
  build();
  return index_bytes_;
}

std::vector<Candidate> FaissIndex::search(const DescriptorMatrix& query, std::size_t row,
                                          std::size_t k) const {
  if (frames_ == 0 || k == 0) return {};
  if (query.is_binary() || query.dims() != dims_)
    throw Error("candidate index: query is " + to_string(query.kind()) + " " +
                std::to_string(query.dims()) + ", the map holds float " + std::to_string(dims_));
  if (frames_ <= params_.scan) {
    last_cost_ = frames_;
    return scan_.search(query, row, k);
  }
  build();
  k = std::min(k, frames_);
  const std::size_t fetch = std::min<std::size_t>(frames_, k * params_.rerank);
  query_.resize(dims_);
  query.row_floats(row, query_.data());
  if (metric_ == FloatMetric::Cosine) normalise(query_.data(), dims_);
  distances_.assign(fetch, 0);
  labels_.assign(fetch, -1);
  faiss::SearchParametersHNSW hnsw_params;
  faiss::SearchParametersIVF ivf_params;
  faiss::SearchParameters* sp = nullptr;
  faiss::Index* core = core_of(index_.get());
  if (dynamic_cast<faiss::IndexHNSW*>(core) != nullptr) {
    hnsw_params.efSearch = static_cast<int>(std::max<std::size_t>(params_.ef, fetch));
    sp = &hnsw_params;
  } else if (dynamic_cast<faiss::IndexIVF*>(core) != nullptr) {
    ivf_params.nprobe = params_.nprobe;
    sp = &ivf_params;
  }
  {
    const OneThread one;
    faiss::hnsw_stats.reset();
    faiss::indexIVF_stats.reset();
    try {
      if (sp != nullptr && core == index_.get())
        index_->search(1, query_.data(), static_cast<faiss::Index::idx_t>(fetch), distances_.data(),
                       labels_.data(), sp);
      else {
        // A pre-transform in front: 1.7.3 does not pass search parameters through it, so
        // they are set on the inner index (ParameterSpace) before the search.
        faiss::ParameterSpace ps;
        if (dynamic_cast<faiss::IndexHNSW*>(core) != nullptr)
          ps.set_index_parameter(index_.get(), "efSearch", hnsw_params.efSearch);
        else if (dynamic_cast<faiss::IndexIVF*>(core) != nullptr)
          ps.set_index_parameter(index_.get(), "nprobe", params_.nprobe);
        index_->search(1, query_.data(), static_cast<faiss::Index::idx_t>(fetch), distances_.data(),
                       labels_.data());
      }
    } catch (const faiss::FaissException& e) {
      throw Error("candidate index '" + name() + "': FAISS search failed: " + e.what());
    }
  }
  std::vector<Candidate> out;
  out.reserve(fetch);
  std::vector<float> qbuf;
  const float* qrow = nullptr;
  for (std::size_t i = 0; i < fetch; ++i) {
    if (labels_[i] < 0) continue;
    const FrameRef f = frame_of(labels_[i]);
    if (qrow == nullptr) qrow = float_row(query, row, qbuf);
    out.push_back({f, float_distance(qrow, *sequences_[f.sequence], f.frame, metric_)});
  }
  last_cost_ = faiss::hnsw_stats.ndis + faiss::indexIVF_stats.ndis + out.size();
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.frame < b.frame;
  });
  if (out.size() > k) out.resize(k);
  return out;
}

}  // namespace seqloc
