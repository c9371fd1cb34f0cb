#include "engine/localizer.hpp"

#include <algorithm>

#include "io/error.hpp"

namespace seqloc {


// A precomputed cost matrix has no descriptors to hash: its candidates come from the exact
// scan of the query's row, behind the same CandidateIndex interface (`row` is the matrix
// row; the query matrix is not used).
class MatrixRowIndex : public CandidateIndex {
 public:
  explicit MatrixRowIndex(const MatrixCosts& m) : m_(m) {}
  void add_sequence(const DescriptorMatrix&) override {
    throw Error("matrix candidate scan: a cost matrix has exactly one reference sequence");
  }
  std::vector<Candidate> search(const DescriptorMatrix&, std::size_t row,
                                std::size_t k) const override {
    if (row >= m_.rows())
      throw Error("matrix candidate scan: row " + std::to_string(row) + " of " +
                  std::to_string(m_.rows()));
    const float* v = m_.row_values(row);
    std::vector<Candidate> all(m_.cols());
    for (std::uint32_t j = 0; j < all.size(); ++j) all[j] = {FrameRef{0, j}, v[j]};
    k = std::min(k, all.size());
    auto better = [](const Candidate& a, const Candidate& b) {
      return a.distance != b.distance ? a.distance < b.distance : a.frame < b.frame;
    };
    std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end(), better);
    all.resize(k);
    return all;
  }
  std::string name() const override { return "matrix-row-scan"; }
  std::size_t size() const override { return m_.cols(); }

 private:
  const MatrixCosts& m_;
};

Localizer::Localizer(const Map& map, LocalizerConfig config) : config_(std::move(config)) {
  if (map.sequence_count() == 0 || map.frame_count() == 0)
    throw Error("localizer: the map has no frames");
  describer_ = std::make_unique<Describer>(config_.descriptor);
  const DescriptorSpec wanted = describer_->spec();
  const std::string why = wanted.mismatch(map.descriptor_spec());
  // A map of descriptors computed elsewhere (.npy) has no describer: query descriptors
  // must then come as descriptors too, and only kind and size are checked.
  external_ = map.descriptor_spec().method == "external";
  if (!external_ && !why.empty())
    throw Error("the config's descriptor does not match the map's: " + why + " (config vs map)");
  std::vector<const DescriptorMatrix*> seqs;
  for (const auto& s : map.sequences()) seqs.push_back(&s.descriptors());
  descriptor_costs_ = std::make_unique<DescriptorCosts>(seqs, config_.float_metric);
  history_ = std::make_unique<DescriptorHistory>(*descriptor_costs_,
                                                 config_.search.relocalization_trace + 1);
  layout_ = std::make_unique<MapLayout>(map);
  index_ = make_candidate_index(config_.candidate_index, config_.float_metric);
  for (const auto& s : map.sequences()) index_->add_sequence(s.descriptors());
  // An index kept outside the process (redis:) must hold this map: say so now, not at the
  // first relocalization.
  index_->check();
  // Built now, with the map loaded, not by the first query that asks it (every stream's
  // first query does): a start-up of seconds is expected, a first answer 8 s late (kd-trees
  // of 10^6 x 512 floats) is not.
  index_->build();
  search_ = std::make_unique<LazySearch>(*layout_, config_.search);
}

Localizer::Localizer(MatrixCosts matrix, LocalizerConfig config) : config_(std::move(config)) {
  matrix_ = std::make_unique<MatrixCosts>(std::move(matrix));
  layout_ = std::make_unique<PlainLayout>(
      std::vector<std::uint32_t>{static_cast<std::uint32_t>(matrix_->cols())});
  index_ = std::make_unique<MatrixRowIndex>(*matrix_);
  history_ = std::make_unique<MatrixHistory>(*matrix_, config_.search.relocalization_trace);
  search_ = std::make_unique<LazySearch>(*layout_, config_.search);
}

Localizer::~Localizer() = default;

LocalizeResult Localizer::run(const QueryCosts& costs, const DescriptorMatrix* query,
                              std::size_t row) {
  std::vector<FrameRef> candidates;
  std::size_t candidate_costs = 0;
  bool unavailable = false;
  const bool asked = search_->needs_candidates();
  if (asked) {
    const std::size_t k = config_.search.relocalization_candidates;
    const DescriptorMatrix none;
    try {
      for (const Candidate& c : index_->search(query ? *query : none, row, k))
        candidates.push_back(c.frame);
      candidate_costs = index_->last_search_cost();
    } catch (const IndexUnavailable&) {
      // The cluster is failing over: this query goes on without candidates (the search
      // asks again at the next one) and says so.
      unavailable = true;
      ++index_unavailable_;
    }
  }
  const QueryAnswer a = search_->step(costs, candidates, history_.get());
  if (record_explored_) search_->explored(explored_);
  LocalizeResult r;
  r.query = a.query;
  r.matched = a.has_node && a.real;
  r.match = a.match;
  r.cost = a.cost;
  r.confidence = a.confidence;
  r.lost = a.lost;
  r.relocalized = a.relocalized;
  r.candidates_searched = asked;
  r.evaluations = a.evaluations + candidate_costs;
  r.candidate_evaluations = candidate_costs;
  r.index_unavailable = unavailable;
  return r;
}

LocalizeResult Localizer::localize(const cv::Mat& image) {
  if (!describer_)
    throw Error("localizer: this localizer runs on a cost matrix; it takes no images");
  if (external_)
    throw Error(
        "localizer: the map holds descriptors computed elsewhere; give query "
        "descriptors (.npy), not images");
  if (scratch_.empty() || scratch_.rows() != 1)
    scratch_ = describer_->kind() == DescriptorKind::Binary
                   ? DescriptorMatrix::binary(1, describer_->dims())
                   : DescriptorMatrix::floats(1, describer_->dims());
  describer_->describe(image, scratch_, 0);
  return localize(scratch_, 0);
}

LocalizeResult Localizer::localize(const DescriptorMatrix& descriptors, std::size_t row) {
  if (!descriptor_costs_)
    throw Error("localizer: this localizer runs on a cost matrix; it takes no descriptors");
  descriptor_costs_->set_query(descriptors, row);
  static_cast<DescriptorHistory&>(*history_).push(descriptors, row);
  return run(*descriptor_costs_, &descriptors, row);
}

LocalizeResult Localizer::localize_next_row() {
  if (!matrix_) throw Error("localizer: no cost matrix to read rows from");
  const std::size_t row = search_->queries();
  matrix_->set_query(row);
  static_cast<MatrixHistory&>(*history_).set_row(row);
  return run(*matrix_, nullptr, row);
}

const QueryCosts& Localizer::last_costs() const {
  if (matrix_) return *matrix_;
  return *descriptor_costs_;
}

std::vector<PathEntry> Localizer::take_final_path() { return search_->take_committed(); }
std::vector<PathEntry> Localizer::finish() {
  // A new stream: its candidates are not traced back into the old one.
  if (matrix_)
    static_cast<MatrixHistory&>(*history_).restart();
  else
    static_cast<DescriptorHistory&>(*history_).clear();
  return search_->finish();
}

void Localizer::reset() {
  if (matrix_)
    history_ = std::make_unique<MatrixHistory>(*matrix_, config_.search.relocalization_trace);
  else
    static_cast<DescriptorHistory&>(*history_).clear();
  search_ = std::make_unique<LazySearch>(*layout_, config_.search);
  explored_.clear();
  index_unavailable_ = 0;
}

}  // namespace seqloc
