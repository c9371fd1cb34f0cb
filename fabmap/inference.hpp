#pragma once
// FAB-MAP 2.0 inference (Cummins and Newman, IJRR 2011) over a set of places, each a
// binary bag of words (one image, or a group of images, paper 002).
//
// Model, as in FAB-MAP: word q of the query is observed (z_q) through a detector from the
// existence e_q of its generator at the place: p(z_q = 1 | e_q = 1) = p_z_given_e,
// p(z_q = 1 | e_q = 0) = p_z_given_not_e. The prior p(e_q = 1) follows from the training
// marginal p(z_q = 1) = p(e_q) p_z_given_e + (1 - p(e_q)) p_z_given_not_e (clamped to
// [0.001, 0.999]); a place seen once has p(e_q = 1 | L) = the posterior after z_q = 1 if q
// was in its bag, after z_q = 0 if not. The observation likelihood is the Chow-Liu
// factorisation p(Z | L) = prod_q p(z_q | z_parent(q), L), with
//   p(z_q | z_p, L) = sum_e p(z_q | e_q = e, z_p) p(e_q = e | L),
//   p(z_q | e_q, z_p) proportional to p(z_q | e_q) p(z_q | z_p) / p(z_q)  (normalised over z_q).
//
// The inverted index (FAB-MAP 2.0's idea): a place's log-likelihood differs from a place
// with an empty bag only through the words in its bag, and the per-word term depends on the
// query only through (z_q, z_parent(q)). So log p(Z | L) = base(Z) + const(L) + sum over the
// words q in the query or with their parent in the query, and in L's bag, of a correction.
// A query therefore visits the posting lists of its own words and their tree children only,
// and the result equals the full evaluation over every word (tested against
// log_likelihoods_brute, which evaluates every word of every place); FAB-MAP 2.0's own
// shortcut drops some of these terms, this one is exact.
//
// New place: FAB-MAP's sampled approximation, p(Z | new) = mean over the sample places
// (training bags) of p(Z | sample). Posterior over the map's N places and "new":
// p(L_i) = (1 - new_place_prior) / N, p(new) = new_place_prior.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fabmap/bags.hpp"
#include "fabmap/chow_liu.hpp"

namespace seqloc::fabmap {

struct DetectorModel {
  double p_z_given_e = 0.39;
  double p_z_given_not_e = 0.0;
  void validate(const std::string& where) const;
};

// Places indexed by word. Add places, then query. Queries use a scratch buffer: one
// PlaceIndex answers one query at a time (use one per thread).
class PlaceIndex {
 public:
  PlaceIndex(const ChowLiuTree& tree, const DetectorModel& detector);

  std::size_t words() const { return children_.size(); }
  std::size_t places() const { return place_const_.size(); }
  std::size_t add_place(const Bag& bag);  // returns its id (0, 1, ...)
  const Bag& bag(std::size_t place) const { return bags_[place]; }

  // log p(Z | L) of every place, through the inverted index.
  std::vector<double> log_likelihoods(const Bag& query) const;
  // The same by evaluating every word of every place (the reference; O(places * words)).
  std::vector<double> log_likelihoods_brute(const Bag& query) const;
  // log p(Z | L) for a place with an empty bag (the common base of every place).
  double base_log_likelihood(const Bag& query) const;
  // Posting-list entries a query visits (its cost).
  std::size_t postings_visited(const Bag& query) const;
  // Bytes held by the index (posting lists, bags, per-place constants).
  std::size_t memory_bytes() const;

 private:
  // term_[q][z][zp][s] = log p(z_q = z | z_parent = zp, L) for a place with s = q in its bag.
  struct Terms {
    double t[2][2][2];
  };
  template <typename F>
  void for_touched(const Bag& query, F&& f) const;  // f(q, z, zp) for q in query or child
  std::vector<Terms> terms_;
  std::vector<std::int32_t> parent_;
  std::vector<std::vector<std::uint32_t>> children_;
  std::vector<std::vector<std::uint32_t>> postings_;  // word -> places with it in their bag
  std::vector<double> place_const_;                   // sum over the bag of D_q(0, 0)
  std::vector<Bag> bags_;
  double base_all_absent_ = 0;  // sum_q term(0, 0, 0)
  mutable std::vector<std::uint8_t> in_query_;
};

struct Posterior {
  std::vector<double> log_p_place;  // log p(L_i | Z), one per place
  double log_p_new = 0;             // log p(new place | Z)
};

// log-sum-exp of `v` (-inf for an empty v).
double log_sum_exp(const std::vector<double>& v);

// The posterior of the map places and "new place" from the places' log-likelihoods and the
// new-place samples' log-likelihoods. Probabilities sum to one. The places share
// 1 - new_place_prior equally, or as `place_prior` says (one weight per place, >= 0, any
// scale; the motion model's prior).
Posterior posterior(const std::vector<double>& place_log_likelihoods,
                    const std::vector<double>& sample_log_likelihoods, double new_place_prior,
                    const std::vector<double>* place_prior = nullptr);

// FAB-MAP's simple motion model, in map order: the weight of place i after a query whose
// place posterior was `previous` is the previous mass of places i - window .. i (the
// vehicle stays or moves forward up to `window` places), mixed with a uniform share
// `uniform` so that a jump anywhere stays possible. Sums to one.
std::vector<double> motion_prior(const std::vector<double>& previous, std::size_t window,
                                 double uniform);

}  // namespace seqloc::fabmap
