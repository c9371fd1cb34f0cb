#include "fabmap/inference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "io/error.hpp"

namespace seqloc::fabmap {

void DetectorModel::validate(const std::string& where) const {
  if (!(p_z_given_e > 0 && p_z_given_e < 1))
    throw make_error(where + ".p_z_given_e", "must be in (0, 1)");
  if (!(p_z_given_not_e >= 0 && p_z_given_not_e < p_z_given_e))
    throw make_error(where + ".p_z_given_not_e", "must be in [0, p_z_given_e)");
}

PlaceIndex::PlaceIndex(const ChowLiuTree& tree, const DetectorModel& detector)
    : parent_(tree.parent),
      children_(tree.words()),
      postings_(tree.words()),
      in_query_(tree.words(), 0) {
  tree.validate("fabmap index");
  detector.validate("fabmap.detector");
  const std::size_t v = tree.words();
  const double pe_z = detector.p_z_given_e, pne_z = detector.p_z_given_not_e;
  terms_.resize(v);
  for (std::size_t q = 0; q < v; ++q) {
    if (parent_[q] >= 0)
      children_[static_cast<std::size_t>(parent_[q])].push_back(static_cast<std::uint32_t>(q));
    const double marg1 = tree.p_z[q];
    const double prior = std::clamp((marg1 - pne_z) / (pe_z - pne_z), 0.001, 0.999);
    // p(e_q = 1 | L) for s = 0 (q not in the place's bag) and s = 1 (in it).
    const double pe_place[2] = {
        (1 - pe_z) * prior / ((1 - pe_z) * prior + (1 - pne_z) * (1 - prior)),
        pe_z * prior / (pe_z * prior + pne_z * (1 - prior))};
    for (int zp = 0; zp < 2; ++zp) {
      const double cond1 = zp ? tree.p_z_given_p[q] : tree.p_z_given_np[q];
      for (int s = 0; s < 2; ++s) {
        double p1 = 0;  // p(z = 1 | zp, L)
        for (int e = 0; e < 2; ++e) {
          const double det1 = e ? pe_z : pne_z;  // p(z = 1 | e)
          // p(z | e, zp) proportional to p(z | e) p(z | zp) / p(z), normalised over z.
          const double num1 = det1 * cond1 / marg1;
          const double num0 = (1 - det1) * (1 - cond1) / (1 - marg1);
          const double pe = e ? pe_place[s] : 1 - pe_place[s];
          p1 += num1 / (num0 + num1) * pe;
        }
        terms_[q].t[1][zp][s] = std::log(p1);
        terms_[q].t[0][zp][s] = std::log1p(-p1);
      }
    }
    base_all_absent_ += terms_[q].t[0][0][0];
  }
}

std::size_t PlaceIndex::add_place(const Bag& bag) {
  const std::size_t id = place_const_.size();
  double c = 0;
  Bag sorted = bag;
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  for (std::uint32_t q : sorted) {
    if (q >= words())
      throw make_error("fabmap index", "word " + std::to_string(q) + " outside the vocabulary");
    c += terms_[q].t[0][0][1] - terms_[q].t[0][0][0];
    postings_[q].push_back(static_cast<std::uint32_t>(id));
  }
  place_const_.push_back(c);
  bags_.push_back(std::move(sorted));
  return id;
}

template <typename F>
void PlaceIndex::for_touched(const Bag& query, F&& f) const {
  for (std::uint32_t q : query) {
    if (q >= words())
      throw make_error("fabmap query", "word " + std::to_string(q) + " outside the vocabulary");
    in_query_[q] = 1;
  }
  for (std::uint32_t q : query) {
    if (in_query_[q] != 1) continue;  // a repeated word: once
    in_query_[q] = 2;
    const int zp = parent_[q] >= 0 && in_query_[static_cast<std::size_t>(parent_[q])] != 0;
    f(q, 1, zp);
    for (std::uint32_t c : children_[q])
      if (!in_query_[c]) f(c, 0, 1);
  }
  for (std::uint32_t q : query) in_query_[q] = 0;
}

double PlaceIndex::base_log_likelihood(const Bag& query) const {
  double base = base_all_absent_;
  for_touched(query, [&](std::uint32_t q, int z, int zp) {
    base += terms_[q].t[z][zp][0] - terms_[q].t[0][0][0];
  });
  return base;
}

std::vector<double> PlaceIndex::log_likelihoods(const Bag& query) const {
  std::vector<double> acc(places(), 0.0);
  double base = base_all_absent_;
  for_touched(query, [&](std::uint32_t q, int z, int zp) {
    const Terms& t = terms_[q];
    base += t.t[z][zp][0] - t.t[0][0][0];
    const double delta = (t.t[z][zp][1] - t.t[z][zp][0]) - (t.t[0][0][1] - t.t[0][0][0]);
    for (std::uint32_t place : postings_[q]) acc[place] += delta;
  });
  for (std::size_t p = 0; p < acc.size(); ++p) acc[p] += base + place_const_[p];
  return acc;
}

std::vector<double> PlaceIndex::log_likelihoods_brute(const Bag& query) const {
  std::vector<std::uint8_t> z(words(), 0), s(words(), 0);
  for (std::uint32_t q : query) {
    if (q >= words())
      throw make_error("fabmap query", "word " + std::to_string(q) + " outside the vocabulary");
    z[q] = 1;
  }
  std::vector<double> out(places(), 0.0);
  for (std::size_t p = 0; p < places(); ++p) {
    for (std::uint32_t q : bags_[p]) s[q] = 1;
    double ll = 0;
    for (std::size_t q = 0; q < words(); ++q) {
      const int zp = parent_[q] >= 0 ? z[static_cast<std::size_t>(parent_[q])] : 0;
      ll += terms_[q].t[z[q]][zp][s[q]];
    }
    out[p] = ll;
    for (std::uint32_t q : bags_[p]) s[q] = 0;
  }
  return out;
}

std::size_t PlaceIndex::postings_visited(const Bag& query) const {
  std::size_t n = 0;
  for_touched(query, [&](std::uint32_t q, int, int) { n += postings_[q].size(); });
  return n;
}

std::size_t PlaceIndex::memory_bytes() const {
  std::size_t b = terms_.size() * sizeof(Terms) + place_const_.size() * sizeof(double);
  for (const auto& p : postings_) b += p.capacity() * sizeof(std::uint32_t) + sizeof(p);
  for (const auto& c : children_) b += c.capacity() * sizeof(std::uint32_t) + sizeof(c);
  for (const auto& g : bags_) b += g.capacity() * sizeof(std::uint32_t) + sizeof(g);
  return b;
}

double log_sum_exp(const std::vector<double>& v) {
  if (v.empty()) return -std::numeric_limits<double>::infinity();
  const double m = *std::max_element(v.begin(), v.end());
  if (!std::isfinite(m)) return m;
  double s = 0;
  for (double x : v) s += std::exp(x - m);
  return m + std::log(s);
}

Posterior posterior(const std::vector<double>& place_ll, const std::vector<double>& sample_ll,
                    double new_place_prior, const std::vector<double>* place_prior) {
  if (!(new_place_prior >= 0 && new_place_prior < 1))
    throw make_error("fabmap.new_place.prior", "must be in [0, 1)");
  const double ninf = -std::numeric_limits<double>::infinity();
  Posterior out;
  const std::size_t n = place_ll.size();
  std::vector<double> a(n);
  const double uniform_prior = n ? std::log((1 - new_place_prior) / static_cast<double>(n)) : ninf;
  if (place_prior) {
    if (place_prior->size() != n) throw make_error("fabmap", "place prior of another length");
    double total = 0;
    for (double w : *place_prior) total += w;
    if (!(total > 0)) throw make_error("fabmap", "place prior without mass");
    for (std::size_t i = 0; i < n; ++i)
      a[i] = place_ll[i] + std::log((1 - new_place_prior) * (*place_prior)[i] / total);
  } else {
    for (std::size_t i = 0; i < n; ++i) a[i] = place_ll[i] + uniform_prior;
  }
  double a_new = ninf;
  if (new_place_prior > 0 && !sample_ll.empty())
    a_new = log_sum_exp(sample_ll) - std::log(static_cast<double>(sample_ll.size())) +
            std::log(new_place_prior);
  // lse = max + log1p(sum of the others' exp(a - max)): the best place's -log p keeps its
  // precision when p is close to one.
  double m = a_new;
  std::size_t arg = n;  // n = the new place
  for (std::size_t i = 0; i < n; ++i)
    if (a[i] > m) m = a[i], arg = i;
  if (!std::isfinite(m)) throw make_error("fabmap", "no place and no new-place sample to compare");
  double rest = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i != arg) rest += std::exp(a[i] - m);
  if (arg != n && std::isfinite(a_new)) rest += std::exp(a_new - m);
  const double lse = m + std::log1p(rest);
  out.log_p_place.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    out.log_p_place[i] = i == arg ? -std::log1p(rest) : a[i] - lse;
  out.log_p_new = arg == n ? -std::log1p(rest) : a_new - lse;
  return out;
}

std::vector<double> motion_prior(const std::vector<double>& previous, std::size_t window,
                                 double uniform) {
  if (!(uniform > 0 && uniform <= 1))
    throw make_error("fabmap.motion.uniform", "must be in (0, 1]");
  const std::size_t n = previous.size();
  std::vector<double> out(n, 0.0);
  if (n == 0) return out;
  double total = 0;
  for (double p : previous) total += p;
  // Running sum of previous[i - window .. i].
  double run = 0;
  for (std::size_t i = 0; i < n; ++i) {
    run += previous[i];
    if (i >= window + 1) run -= previous[i - window - 1];
    out[i] = std::max(0.0, run);
  }
  double moved = 0;
  for (double w : out) moved += w;
  const double u = moved > 0 && total > 0 ? uniform : 1.0;
  for (double& w : out) w = (moved > 0 ? (1 - u) * w / moved : 0.0) + u / static_cast<double>(n);
  return out;
}

}  // namespace seqloc::fabmap
