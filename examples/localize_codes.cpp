// A map built in code from binary codes, and a noisy drive of the same route localized
// against it - a program built against the installed package (examples/CMakeLists.txt):
//   find_package(seqloc) ; target_link_libraries(app PRIVATE seqloc::seqloc)
// Give it a map folder and a config to localize image files instead:
//   localize_codes MAP CONFIG IMAGE...
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include <seqloc/seqloc.hpp>

namespace sl = seqloc::api;

int main(int argc, char** argv) try {
  if (argc >= 4) {  // a saved map and images
    sl::Localizer loc(sl::Map::load(argv[1]), sl::load_config(argv[2]));
    for (int i = 3; i < argc; ++i) {
      const sl::Answer a = loc.localize_file(argv[i]);
      std::printf("%zu,%s,%lld,%.4f\n", a.query, a.sequence.c_str(), (long long)a.frame, *a.confidence);
    }
    return 0;
  }
  std::mt19937_64 rng(42);
  auto route = std::make_shared<std::vector<std::uint64_t>>(4 * 500);  // 500 codes of 256 bits
  for (auto& w : *route) w = rng();
  sl::SequenceInput day{"day", "", {sl::DescriptorKind::Binary, route->data(), 500, 256, route}, {}};
  sl::Localizer loc(sl::Map::from_descriptors({day}), sl::Config{});
  int right = 0;
  for (std::size_t k = 0; k < 500; ++k) {
    std::uint64_t q[4] = {(*route)[4 * k], (*route)[4 * k + 1], (*route)[4 * k + 2], (*route)[4 * k + 3]};
    for (int f = 0; f < 40; ++f) q[rng() % 4] ^= std::uint64_t{1} << (rng() % 64);  // rain
    const sl::Answer a = loc.localize_words({q, 4});
    right += a.matched() && a.frame >= (long long)k - 1 && a.frame <= (long long)k + 1;
  }
  std::printf("seqloc %s: %d of 500 queries within one frame\n", SEQLOC_VERSION_STRING, right);
  return right >= 450 ? 0 : 1;
} catch (const seqloc::Error& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
