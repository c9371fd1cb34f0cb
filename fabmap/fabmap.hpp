#pragma once
// FAB-MAP 2.0 over the places of a map: the model's tree and new-place samples, the
// config's detector model and new-place prior, one PlaceIndex for the map's places and one
// for the samples. query() gives the posterior of every place and of "new place".
#include <cstddef>
#include <vector>

#include "fabmap/config.hpp"
#include "fabmap/inference.hpp"
#include "fabmap/model.hpp"

namespace seqloc::fabmap {

class FabMap {
 public:
  FabMap(const FabMapModel& model, const FabMapConfig& config);
  std::size_t add_place(const Bag& bag) { return places_.add_place(bag); }
  std::size_t places() const { return places_.places(); }
  const PlaceIndex& place_index() const { return places_; }
  const PlaceIndex& sample_index() const { return samples_; }
  // With `place_prior` (one weight per place, e.g. motion_prior), else a uniform prior.
  Posterior query(const Bag& bag, const std::vector<double>* place_prior = nullptr) const;
  // Posting entries of the places and of the samples a query visits.
  std::size_t postings_visited(const Bag& bag) const {
    return places_.postings_visited(bag) + samples_.postings_visited(bag);
  }

 private:
  PlaceIndex places_, samples_;
  double new_place_prior_;
};

}  // namespace seqloc::fabmap
