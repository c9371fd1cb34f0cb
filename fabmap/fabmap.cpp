#include "fabmap/fabmap.hpp"

namespace seqloc::fabmap {

FabMap::FabMap(const FabMapModel& model, const FabMapConfig& config)
    : places_(model.tree, config.detector),
      samples_(model.tree, config.detector),
      new_place_prior_(config.new_place_prior) {
  for (const Bag& b : model.samples) samples_.add_place(b);
}

Posterior FabMap::query(const Bag& bag, const std::vector<double>* place_prior) const {
  return posterior(places_.log_likelihoods(bag), samples_.log_likelihoods(bag), new_place_prior_,
                   place_prior);
}

}  // namespace seqloc::fabmap
