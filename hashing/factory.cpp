#include "hashing/auto_index.hpp"
#include "hashing/candidate_index.hpp"
#include "hashing/index_spec.hpp"
#include "hashing/kdtree_index.hpp"
#include "hashing/lsh_index.hpp"
#include "io/error.hpp"
#ifdef SEQLOC_HAVE_REDIS
#include "hashing/redis/index.hpp"
#endif
#ifdef SEQLOC_HAVE_FAISS
#include "hashing/faiss_index.hpp"
#endif

namespace seqloc {

std::unique_ptr<CandidateIndex> make_candidate_index(const std::string& text, FloatMetric metric) {
  // FAISS factory strings have commas of their own ("IVF4096,PQ64"): parsed apart.
  if (text == "faiss" || text.rfind("faiss:", 0) == 0) {
#ifdef SEQLOC_HAVE_FAISS
    return std::make_unique<FaissIndex>(parse_faiss_spec(text), metric);
#else
    throw Error("candidate index '" + text +
                "': this build has no FAISS support (Debian's libfaiss-dev was not found when it "
                "was configured)");
#endif
  }
  const IndexSpec spec = parse_index_spec(text);
  if (spec.name == "auto") {
    spec.allow_only({});
    return std::make_unique<AutoIndex>(metric);
  }
  if (spec.name == "exact") {
    spec.allow_only({});
    return std::make_unique<ExactScanIndex>(metric);
  }
  if (spec.name == "lsh") {
    spec.allow_only({"tables", "key", "probe", "seed", "scan"});
    LshParams p;
    p.tables = static_cast<std::uint32_t>(spec.get("tables", p.tables, 1, 64));
    p.key = static_cast<std::uint32_t>(spec.get("key", p.key, 1, 24));
    p.probe = static_cast<std::uint32_t>(spec.get("probe", p.probe, 0, 2));
    p.seed = spec.get("seed", p.seed, 0, ~std::uint64_t{0});
    p.scan = spec.get("scan", p.scan, 0, ~std::uint64_t{0});
    return std::make_unique<LshIndex>(p, metric);
  }
  if (spec.name == "kdtree") {
    spec.allow_only({"trees", "checks", "leaf", "seed", "scan"});
    KdTreeParams p;
    p.trees = static_cast<std::uint32_t>(spec.get("trees", p.trees, 1, 64));
    p.checks = static_cast<std::uint32_t>(spec.get("checks", p.checks, 1, 1u << 24));
    p.leaf = static_cast<std::uint32_t>(spec.get("leaf", p.leaf, 1, 1024));
    p.seed = spec.get("seed", p.seed, 0, ~std::uint64_t{0});
    p.scan = spec.get("scan", p.scan, 0, ~std::uint64_t{0});
    return std::make_unique<KdTreeIndex>(p, metric);
  }
  if (spec.name == "redis") {
#ifdef SEQLOC_HAVE_REDIS
    return std::make_unique<RedisIndex>(parse_redis_index_spec(spec), metric);
#else
    throw Error("candidate index '" + text +
                "': this build has no Redis support (hiredis, Debian's libhiredis-dev, was not "
                "found when it was configured)");
#endif
  }
  throw Error("candidate index '" + text + "': unknown index '" + spec.name +
              "' (available: auto, exact, lsh, kdtree, faiss, redis)");
}

}  // namespace seqloc
