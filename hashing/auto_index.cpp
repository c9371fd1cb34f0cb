#include "hashing/auto_index.hpp"

#include "io/error.hpp"

namespace seqloc {

std::string auto_index_spec(DescriptorKind kind, std::size_t dims, std::size_t frames,
                            bool pq_codes) {
  if (kind == DescriptorKind::Binary) {
    if (frames <= 20'000) return "exact";
    if (frames <= 30'000) return "lsh:tables=6,key=9,probe=1";
    if (frames <= 300'000) return "lsh:tables=6,key=13,probe=1";
    return "lsh:tables=8,key=20,probe=1";
  }
  if (frames <= 2'000 || frames * dims <= (std::size_t{1} << 24)) return "exact";
  // PQ codes: the scan of the codes through one table a query (features/pq.hpp), as FAISS's
  // IndexPQ does. Measured (bench scaling, 10^5 x 4096 as 128-byte codes): 6.5 ms a scan and
  // the true place among the 10 in 1.00 of the queries; kd-trees over the decoded codes
  // found it in 0.07.
  if (pq_codes) return "exact";
  // Seeded kd-trees, not FAISS: measured on this machine at 10^5 x 512 (docs/scale.md) the
  // kd-trees built in 3-4 s, FAISS HNSW32 had not finished after 4.5 CPU minutes (Debian's
  // 1.7.3, one thread for reproducible graphs) and IVF / PQ training is slow on reference BLAS.
  if (frames <= 300'000) return "kdtree:trees=4,checks=256";
  return "kdtree:trees=4,checks=1024";
}

void AutoIndex::add_sequence(const DescriptorMatrix& d) {
  if (!sequences_.empty() &&
      (d.kind() != sequences_[0]->kind() || d.dims() != sequences_[0]->dims()))
    throw Error("candidate index: sequence of " + to_string(d.kind()) + " " +
                std::to_string(d.dims()) + " does not match the index's " +
                to_string(sequences_[0]->kind()) + " " + std::to_string(sequences_[0]->dims()));
  sequences_.push_back(&d);
  frames_ += d.rows();
  inner_.reset();
}

std::string AutoIndex::chosen() const {
  if (sequences_.empty()) return "";
  return auto_index_spec(sequences_[0]->kind(), sequences_[0]->dims(), frames_,
                         sequences_[0]->is_pq());
}

const CandidateIndex& AutoIndex::inner() const {
  if (!inner_) {
    const std::string spec = sequences_.empty() ? "exact" : chosen();
    inner_ = make_candidate_index(spec, metric_);
    for (const DescriptorMatrix* s : sequences_) inner_->add_sequence(*s);
  }
  return *inner_;
}

std::string AutoIndex::name() const {
  if (sequences_.empty()) return "auto";
  return "auto -> " + inner().name();
}

std::vector<Candidate> AutoIndex::search(const DescriptorMatrix& query, std::size_t row,
                                         std::size_t k) const {
  return inner().search(query, row, k);
}
std::size_t AutoIndex::memory_bytes() const { return inner().memory_bytes(); }
void AutoIndex::build() const { inner().build(); }
void AutoIndex::check() const { inner().check(); }
std::size_t AutoIndex::last_search_cost() const { return inner().last_search_cost(); }

}  // namespace seqloc
