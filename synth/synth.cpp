#include "synth/synth.hpp"

#include <stdlib.h>  // mkdtemp, mkstemp
#include <unistd.h>  // close

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <system_error>
#include <thread>

#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/parallel.hpp"

namespace seqloc {
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------- random numbers
// splitmix64's finaliser as the hash of everything, xoshiro256** for streams. Draws
// are our own so that the output never depends on the standard library.
constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;
constexpr double kPi = 3.14159265358979323846;

inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
inline std::uint64_t hash2(std::uint64_t a, std::uint64_t b) {
  return mix64(mix64(a + kGolden) ^ (b * 0xD6E8FEB86659FD93ULL + 0x632BE59BD9B4E019ULL));
}
inline std::uint64_t hash3(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return hash2(hash2(a, b), c);
}
std::uint64_t hash_string(const std::string& s) {  // FNV-1a
  std::uint64_t h = 0xCBF29CE484222325ULL;
  for (unsigned char ch : s) h = (h ^ ch) * 0x100000001B3ULL;
  return mix64(h);
}
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& w : s_) {
      seed += kGolden;
      w = mix64(seed);
    }
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  double uniform() { return unit(next()); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }
  // Box-Muller, one value per call.
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  // Sum of four 16-bit uniforms, scaled to unit variance: close to Gaussian and cheap
  // enough for per-pixel sensor noise.
  float fast_normal() {
    const std::uint64_t r = next();
    const double sum = static_cast<double>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) +
                                           ((r >> 32) & 0xFFFF) + (r >> 48)) /
                       65536.0;
    return static_cast<float>((sum - 2.0) * 1.7320508075688772);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

// ---------------------------------------------------------------- value noise
inline double lattice(std::int64_t ix, std::int64_t iy, std::uint64_t salt) {
  return unit(mix64(salt + static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL +
                    static_cast<std::uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL));
}
// floor() without a libm call (baseline x86-64 has no rounding instruction).
inline std::int64_t ifloor(double v) {
  const auto i = static_cast<std::int64_t>(v);
  return v < static_cast<double>(i) ? i - 1 : i;
}
inline double ffloor(double v) { return static_cast<double>(ifloor(v)); }
inline double smooth(double t) { return t * t * (3.0 - 2.0 * t); }
inline double clamp01(double v) { return v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v); }
inline double smoothstep(double a, double b, double v) {
  return smooth(clamp01((v - a) / (b - a)));
}
inline double frac(double v) { return v - ffloor(v); }

double value_noise(double x, double y, std::uint64_t salt) {
  const std::int64_t ix = ifloor(x), iy = ifloor(y);
  const double fx = static_cast<double>(ix), fy = static_cast<double>(iy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  const double a = lattice(ix, iy, salt), b = lattice(ix + 1, iy, salt);
  const double c = lattice(ix, iy + 1, salt), d = lattice(ix + 1, iy + 1, salt);
  return a + (b - a) * tx + (c - a) * ty + (a - b - c + d) * tx * ty;
}
double noise1(double x, std::uint64_t salt) {
  const std::int64_t ix = ifloor(x);
  const double t = smooth(x - static_cast<double>(ix));
  const double a = lattice(ix, 0, salt), b = lattice(ix + 1, 0, salt);
  return a + (b - a) * t;
}
// Multi-octave noise in [0, 1].
double fbm(double x, double y, std::uint64_t salt, int octaves) {
  double sum = 0.0, amp = 0.5, norm = 0.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * value_noise(x, y, salt + static_cast<std::uint64_t>(o) * kGolden);
    norm += amp;
    x *= 2.03;
    y *= 2.03;
    amp *= 0.5;
  }
  return sum / norm;
}
double fbm1(double x, std::uint64_t salt, int octaves) {
  double sum = 0.0, amp = 0.5, norm = 0.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * noise1(x, salt + static_cast<std::uint64_t>(o) * kGolden);
    norm += amp;
    x *= 2.03;
    amp *= 0.5;
  }
  return sum / norm;
}

// ---------------------------------------------------------------- colours
struct Rgb {
  double r = 0, g = 0, b = 0;
};
inline Rgb operator*(Rgb a, double k) { return {a.r * k, a.g * k, a.b * k}; }
inline Rgb operator*(Rgb a, Rgb b) { return {a.r * b.r, a.g * b.g, a.b * b.b}; }
inline Rgb operator+(Rgb a, Rgb b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
inline Rgb mix(Rgb a, Rgb b, double t) { return a * (1.0 - t) + b * t; }
const Rgb kSnow{0.90, 0.92, 0.96};

Rgb pick(const Rgb* palette, int n, double u) {
  return palette[std::min(n - 1, static_cast<int>(u * n))];
}
const Rgb kFacades[] = {{0.55, 0.25, 0.18}, {0.72, 0.62, 0.46}, {0.55, 0.55, 0.55},
                        {0.82, 0.80, 0.74}, {0.40, 0.46, 0.55}, {0.78, 0.66, 0.30},
                        {0.45, 0.30, 0.22}, {0.62, 0.70, 0.64}, {0.70, 0.45, 0.40},
                        {0.30, 0.32, 0.36}};
const Rgb kVivid[] = {{0.10, 0.25, 0.70}, {0.75, 0.10, 0.10}, {0.10, 0.50, 0.20},
                      {0.85, 0.70, 0.10}, {0.90, 0.90, 0.90}, {0.85, 0.40, 0.05}};
const Rgb kWalls[] = {
    {0.60, 0.58, 0.54}, {0.55, 0.28, 0.20}, {0.75, 0.72, 0.65}, {0.35, 0.34, 0.33}};

// ---------------------------------------------------------------- the world
// Perpendicular distances of the scenery layers from the route (metres), cell sizes
// along it. Each cell holds at most one object, drawn from the hash of its index.
constexpr double kCamHeight = 1.6;
constexpr double kNearD = 5.5, kNearCell = 9.0;
constexpr double kLowD = 9.0, kLowCell = 6.0;
constexpr double kBldD = 16.0, kBldCell = 14.0;
constexpr double kBackD = 38.0, kBackCell = 22.0;
constexpr double kHillD = 500.0;
constexpr double kHalfFov = 35.0 * kPi / 180.0;
constexpr double kHorizon = 0.52;  // horizon row as a fraction of the height
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Shade {
  Rgb albedo;
  Rgb emissive;  // scaled by night_lights, not by gain
};

enum NearType { kNone = 0, kLamp, kTree, kSign, kBush };
struct NearObject {
  int type = kNone;
  double c = 0, w = 0, h = 0, cz = 0, rx = 1, rz = 1;
  Rgb col, col2;
  std::uint64_t id = 0;
};
NearObject near_object(std::uint64_t salt, std::int64_t cell) {
  NearObject o;
  o.id = hash2(salt, static_cast<std::uint64_t>(cell));
  Rng r(o.id);
  if (r.uniform() < 0.40) return o;
  const double base = static_cast<double>(cell) * kNearCell;
  const double t = r.uniform();
  if (t < 0.34) {
    o.type = kLamp;
    o.w = r.uniform(0.16, 0.26);
    o.h = r.uniform(5.5, 7.5);
    o.c = base + r.uniform(1.0, kNearCell - 1.0);
    o.col = Rgb{0.32, 0.33, 0.35} * r.uniform(0.7, 1.3);
  } else if (t < 0.70) {
    o.type = kTree;
    o.w = r.uniform(0.28, 0.45);
    o.rx = r.uniform(1.2, 2.6);
    o.rz = r.uniform(1.4, 3.0);
    o.h = r.uniform(1.6, 3.0);
    o.cz = o.h + o.rz * 0.7;
    o.c = base + r.uniform(o.rx + 0.2, kNearCell - o.rx - 0.2);
    o.col = Rgb{r.uniform(0.10, 0.30), r.uniform(0.28, 0.50), r.uniform(0.06, 0.18)};
    o.col2 = Rgb{0.30, 0.21, 0.13} * r.uniform(0.7, 1.2);
  } else if (t < 0.82) {
    o.type = kSign;
    o.w = r.uniform(0.7, 1.3);   // panel width
    o.h = r.uniform(1.9, 2.6);   // panel bottom
    o.rz = r.uniform(0.5, 0.9);  // panel height
    o.c = base + r.uniform(1.0, kNearCell - 1.0);
    o.col = pick(kVivid, 6, r.uniform());
  } else {
    o.type = kBush;
    o.rx = r.uniform(0.8, 2.0);
    o.rz = r.uniform(0.5, 1.3);
    o.c = base + r.uniform(o.rx, kNearCell - o.rx);
    o.col = Rgb{r.uniform(0.12, 0.28), r.uniform(0.25, 0.42), r.uniform(0.05, 0.14)};
  }
  return o;
}

enum LowType { kLowNone = 0, kWall, kHedge, kFence };
struct LowObject {
  int type = kLowNone;
  double h = 0;
  Rgb col;
};
LowObject low_object(std::uint64_t salt, std::int64_t cell) {
  LowObject o;
  const double x = static_cast<double>(cell);
  const double t = noise1(x * 0.37, salt);  // slowly varying: runs of the same kind
  if (t < 0.40) return o;
  o.type = t < 0.58 ? kWall : (t < 0.78 ? kHedge : kFence);
  o.h = 0.7 + 1.5 * noise1(x * 0.5 + 17.0, salt + 1);
  const double c = noise1(x * 0.21 + 5.0, salt + 2);
  if (o.type == kWall) o.col = pick(kWalls, 4, c);
  if (o.type == kHedge) o.col = Rgb{0.12 + 0.1 * c, 0.30 + 0.1 * c, 0.08};
  if (o.type == kFence) o.col = mix(Rgb{0.45, 0.32, 0.20}, Rgb{0.60, 0.62, 0.62}, c);
  return o;
}

struct Building {
  bool present = false;
  double a = 0, b = 0, h = 0;
  double floor_h = 3, win_spacing = 2.5, win_w = 0.5, win_h = 0.45, lit = 0.5, door = 0;
  Rgb facade, trim;
  std::uint64_t id = 0;
};
Building building(std::uint64_t salt, std::int64_t cell, double cell_len, double hmin, double hmax,
                  double p_present) {
  Building o;
  o.id = hash2(salt, static_cast<std::uint64_t>(cell));
  Rng r(o.id);
  if (r.uniform() > p_present) return o;
  o.present = true;
  const double base = static_cast<double>(cell) * cell_len;
  o.a = base + r.uniform(0.0, 0.22 * cell_len);
  o.b = base + cell_len - r.uniform(0.0, 0.22 * cell_len);
  o.h = r.uniform(hmin, hmax);
  o.floor_h = r.uniform(2.8, 3.6);
  o.win_spacing = r.uniform(1.8, 3.4);
  o.win_w = r.uniform(0.3, 0.7);
  o.win_h = r.uniform(0.3, 0.55);
  o.lit = r.uniform(0.15, 0.7);
  o.door = r.uniform(o.a + 1.0, std::max(o.a + 1.0, o.b - 1.0));
  o.facade = pick(kFacades, 10, r.uniform()) * r.uniform(0.8, 1.15);
  o.trim = mix(o.facade, Rgb{0.2, 0.2, 0.2}, r.uniform(0.3, 0.8));
  return o;
}

// Caches the last cell's object: neighbouring columns mostly see the same cell.
template <typename T, typename Make>
struct CellCache {
  std::int64_t cell = std::numeric_limits<std::int64_t>::min();
  T obj;
  const T& get(std::int64_t c, Make make) {
    if (c != cell) {
      cell = c;
      obj = make(c);
    }
    return obj;
  }
};

struct Scene {
  std::uint64_t salt = 0;
  const SynthCondition* cond = nullptr;
  double snow = 0;

  // --- near layer: objects at (u, z) of the plane, true when hit.
  bool near_hit(const NearObject& o, double u, double z, Shade& s) const {
    if (o.type == kNone || z < 0) return false;
    const double du = u - o.c;
    switch (o.type) {
      case kLamp:
        if (std::abs(du) < o.w * 0.5 && z < o.h) {
          s.albedo = o.col * (0.85 + 0.3 * value_noise(u * 8.0, z * 0.5, salt + 11));
          return true;
        }
        if (std::abs(du) < 0.38 && z >= o.h && z < o.h + 0.28) {
          s.albedo = Rgb{0.75, 0.75, 0.7};
          s.emissive = Rgb{1.6, 1.35, 0.8};
          return true;
        }
        return false;
      case kTree: {
        const double ex = du / o.rx, ez = (z - o.cz) / o.rz;
        const double leaf = fbm(u * 2.2, z * 2.2, salt + 12, 2);
        if (ex * ex + ez * ez < 0.78 + 0.45 * leaf) {
          Rgb c = o.col * (0.55 + 0.9 * leaf) * (0.8 + 0.2 * clamp01(ez + 1.0));
          if (snow > 0) c = mix(c, kSnow, snow * 0.6 * smoothstep(0.35, 0.7, leaf + 0.3 * ez));
          s.albedo = c;
          return true;
        }
        if (std::abs(du) < o.w * 0.5 && z < o.cz) {
          s.albedo = o.col2 * (0.8 + 0.4 * value_noise(u * 10.0, z * 3.0, salt + 13));
          return true;
        }
        return false;
      }
      case kSign:
        if (std::abs(du) < o.w * 0.5 && z >= o.h && z < o.h + o.rz) {
          const bool border =
              std::abs(du) > o.w * 0.5 - 0.07 || z < o.h + 0.07 || z > o.h + o.rz - 0.07;
          const bool glyph = value_noise(u * 6.0, z * 6.0, o.id) > 0.62;
          s.albedo = border || glyph ? Rgb{0.9, 0.9, 0.9} : o.col;
          return true;
        }
        if (std::abs(du) < 0.05 && z < o.h) {
          s.albedo = Rgb{0.5, 0.5, 0.52};
          return true;
        }
        return false;
      case kBush: {
        const double ex = du / o.rx, ez = z / o.rz;
        const double leaf = fbm(u * 3.0, z * 3.0, salt + 14, 2);
        if (ex * ex + ez * ez < 0.75 + 0.5 * leaf) {
          Rgb c = o.col * (0.6 + 0.8 * leaf);
          if (snow > 0) c = mix(c, kSnow, snow * 0.7 * smoothstep(0.3, 0.6, leaf + 0.3 * ez));
          s.albedo = c;
          return true;
        }
        return false;
      }
    }
    return false;
  }

  bool low_hit(const LowObject& o, double u, double z, Shade& s) const {
    if (o.type == kLowNone || z < 0) return false;
    if (o.type == kHedge) {
      const double top = o.h * (0.9 + 0.2 * value_noise(u * 1.5, 0.5, salt + 21));
      if (z > top) return false;
      const double leaf = fbm(u * 3.0, z * 3.0, salt + 22, 2);
      Rgb c = o.col * (0.6 + 0.8 * leaf);
      if (snow > 0 && z > top - 0.25) c = mix(c, kSnow, snow);
      s.albedo = c;
      return true;
    }
    if (z > o.h) return false;
    if (o.type == kFence) {
      const bool rail = std::abs(z - o.h * 0.8) < 0.06 || std::abs(z - o.h * 0.25) < 0.06;
      if (!rail && frac(u / 0.32) > 0.55) return false;  // gaps between slats
      s.albedo = o.col * (0.8 + 0.4 * value_noise(u * 4.0, z * 8.0, salt + 23));
      return true;
    }
    // Wall: bricks / blocks.
    const double row = ffloor(z / 0.3);
    const double bu = u / 0.9 + 0.5 * row;
    const bool joint = frac(z / 0.3) < 0.12 || frac(bu) < 0.05;
    Rgb c =
        o.col *
        (joint ? 0.7 : 0.85 + 0.3 * lattice(ifloor(bu), static_cast<std::int64_t>(row), salt + 24));
    if (snow > 0 && z > o.h - 0.12) c = mix(c, kSnow, snow);
    s.albedo = c;
    return true;
  }

  bool building_hit(const Building& o, double u, double z, Shade& s, bool detailed) const {
    if (!o.present || z < 0 || z > o.h || u < o.a || u > o.b) return false;
    const double tex = fbm(u * 0.9, z * 0.9, salt + 31, 2);
    Rgb c = o.facade * (0.8 + 0.4 * tex);
    if (z > o.h - 0.45) {
      c = o.trim;
      if (snow > 0 && z > o.h - 0.15) c = mix(c, kSnow, snow);
      s.albedo = c;
      return true;
    }
    const double fl = ffloor(z / o.floor_h);
    const double fz = z / o.floor_h - fl;
    const double col = (u - o.a - 0.4) / o.win_spacing;
    const double fc = frac(col);
    if (fl == 0 && std::abs(u - o.door) < 0.6 && z < 2.2) {
      s.albedo = detailed ? Rgb{0.25, 0.16, 0.10} : o.trim;
      return true;
    }
    const bool window = fz > 0.30 && fz < 0.30 + o.win_h && std::abs(fc - 0.5) < o.win_w * 0.5 &&
                        u > o.a + 0.5 && u < o.b - 0.5 && z < o.h - 0.6;
    if (window) {
      const auto wid =
          hash3(o.id, static_cast<std::uint64_t>(fl), static_cast<std::uint64_t>(ifloor(col)));
      const double wu = unit(wid);
      s.albedo = Rgb{0.10, 0.12, 0.16} + Rgb{0.18, 0.2, 0.24} * (0.5 * tex + 0.4 * wu);
      if (wu < o.lit) s.emissive = Rgb{1.0, 0.78, 0.42} * (0.5 + 0.6 * unit(mix64(wid)));
      return true;
    }
    if (detailed && fz < 0.06) c = c * 0.82;  // floor band
    s.albedo = c;
    return true;
  }

  double hill_top(double u) const { return 20.0 + 130.0 * fbm1(u / 260.0, salt + 41, 3); }
  void hill_shade(double u, double z, Shade& s) const {
    const double t = fbm(u * 0.04, z * 0.08, salt + 42, 2);
    Rgb c = mix(Rgb{0.16, 0.26, 0.14}, Rgb{0.32, 0.36, 0.30}, t);
    c = mix(c, Rgb{0.55, 0.62, 0.72}, 0.45);  // aerial perspective
    if (snow > 0) c = mix(c, kSnow * 0.95, snow * smoothstep(0.3, 0.6, t + 0.2));
    s.albedo = c;
  }

  // Ground at perpendicular distance w (from the route) and along-track u.
  void ground_shade(double u, double w, Shade& s) const {
    Rgb c;
    double snow_here = snow;
    if (w < 3.8) {
      c = Rgb{0.2, 0.2, 0.21} * (0.8 + 0.4 * fbm(u * 1.5, w * 1.5, salt + 51, 2));
      snow_here *= 0.5;  // the road is cleared
    } else if (w < 4.0) {
      c = Rgb{0.55, 0.55, 0.53};
    } else if (w < 5.3) {
      const bool joint = frac(u / 1.2) < 0.05 || frac((w - 4.0) / 0.65) < 0.06;
      c = Rgb{0.5, 0.48, 0.45} * (joint ? 0.7 : 0.9 + 0.2 * value_noise(u, w, salt + 52));
    } else {
      // Verge / yards: a surface per cell.
      const double cell = ffloor(u / (w < 9.0 ? kNearCell : kBldCell));
      const double kind = unit(hash3(salt + 53, w < 9.0 ? 1 : 2,
                                     static_cast<std::uint64_t>(static_cast<std::int64_t>(cell))));
      const double tex = fbm(u * 2.0, w * 2.0, salt + 54, 2);
      if (w > kBackD) {
        c = Rgb{0.22, 0.32, 0.14} * (0.7 + 0.6 * tex);
      } else if (kind < 0.45) {
        c = Rgb{0.20, 0.36, 0.11} * (0.7 + 0.6 * tex);  // grass
      } else if (kind < 0.65) {
        c = Rgb{0.46, 0.43, 0.37} * (0.75 + 0.5 * tex);  // gravel
      } else if (kind < 0.8) {
        c = Rgb{0.36, 0.27, 0.18} * (0.75 + 0.5 * tex);  // soil
      } else if (kind < 0.9) {
        const double fl = value_noise(u * 6.0, w * 6.0, salt + 55);
        c = fl > 0.78 ? Rgb{0.8, 0.25, 0.3} : Rgb{0.22, 0.38, 0.12} * (0.7 + 0.6 * tex);
      } else {
        c = Rgb{0.30, 0.30, 0.31} * (0.8 + 0.4 * tex);  // paved
        if (frac(u / 2.6) < 0.06) c = Rgb{0.8, 0.8, 0.78};
      }
    }
    if (snow_here > 0) {
      const double n = value_noise(u * 0.7, w * 0.7, salt + 56);
      c = mix(c, kSnow * (0.9 + 0.1 * n), snow_here * smoothstep(0.1, 0.5, n + 0.2));
    }
    s.albedo = c;
  }
};

struct Image3 {
  int w = 0, h = 0;
  std::vector<float> px;  // RGB
  float* at(int x, int y) { return &px[3 * (static_cast<std::size_t>(y) * w + x)]; }
};

void blend(Image3& im, int x, int y, Rgb c, double alpha) {
  if (x < 0 || y < 0 || x >= im.w || y >= im.h) return;
  float* p = im.at(x, y);
  const auto a = static_cast<float>(alpha);
  p[0] = p[0] * (1 - a) + static_cast<float>(c.r) * a;
  p[1] = p[1] * (1 - a) + static_cast<float>(c.g) * a;
  p[2] = p[2] * (1 - a) + static_cast<float>(c.b) * a;
}

void fill_ellipse(Image3& im, double cx, double cy, double rx, double ry, Rgb c, double alpha) {
  const int x0 = std::max(0, static_cast<int>(std::floor(cx - rx)));
  const int x1 = std::min(im.w - 1, static_cast<int>(std::ceil(cx + rx)));
  const int y0 = std::max(0, static_cast<int>(std::floor(cy - ry)));
  const int y1 = std::min(im.h - 1, static_cast<int>(std::ceil(cy + ry)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double ex = (x + 0.5 - cx) / rx, ey = (y + 0.5 - cy) / ry;
      if (ex * ex + ey * ey <= 1.0) blend(im, x, y, c, alpha);
    }
}

void fill_rect(Image3& im, double x0, double y0, double x1, double y1, Rgb c) {
  const int a = std::max(0, static_cast<int>(std::floor(x0)));
  const int b = std::min(im.w, static_cast<int>(std::ceil(x1)));
  const int d = std::max(0, static_cast<int>(std::floor(y0)));
  const int e = std::min(im.h, static_cast<int>(std::ceil(y1)));
  for (int y = d; y < e; ++y)
    for (int x = a; x < b; ++x) blend(im, x, y, c * (0.9 + 0.1 * (y - d) / std::max(1, e - d)), 1);
}

// Separable Gaussian blur with clamped borders, in plain C++ so that the output does
// not depend on OpenCV's SIMD paths.
void gaussian_blur(Image3& im, double sigma) {
  if (sigma < 0.05) return;
  const int r = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
  std::vector<float> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i)
    sum += k[i + r] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (auto& v : k) v = static_cast<float>(v / sum);
  const int w = im.w, h = im.h;
  const std::size_t row = 3 * static_cast<std::size_t>(w);
  thread_local std::vector<float> tmp, pad;
  tmp.resize(im.px.size());
  pad.resize(row + 6 * static_cast<std::size_t>(r));
  // Horizontal: each row padded with copies of its end pixels.
  for (int y = 0; y < h; ++y) {
    const float* src = &im.px[y * row];
    for (int i = 0; i < r; ++i)
      for (int ch = 0; ch < 3; ++ch) {
        pad[3 * i + ch] = src[ch];
        pad[3 * (r + w + i) + ch] = src[row - 3 + ch];
      }
    std::copy(src, src + row, pad.begin() + 3 * r);
    float* dst = &tmp[y * row];
    std::fill(dst, dst + row, 0.f);
    for (int i = 0; i <= 2 * r; ++i) {
      const float ki = k[i];
      const float* p = &pad[3 * static_cast<std::size_t>(i)];
      for (std::size_t j = 0; j < row; ++j) dst[j] += ki * p[j];
    }
  }
  // Vertical: clamped rows.
  for (int y = 0; y < h; ++y) {
    float* dst = &im.px[y * row];
    std::fill(dst, dst + row, 0.f);
    for (int i = -r; i <= r; ++i) {
      const float ki = k[i + r];
      const float* p = &tmp[std::clamp(y + i, 0, h - 1) * row];
      for (std::size_t j = 0; j < row; ++j) dst[j] += ki * p[j];
    }
  }
}

std::string fmt_double(double v) {
  if (std::isnan(v)) return ".nan";
  char buf[64];
  for (int prec = 6; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// ---------------------------------------------------------------- fields
struct ConditionField {
  const char* name;
  double SynthCondition::*ptr;
  double lo, hi;
};
const ConditionField kConditionFields[] = {
    {"gain", &SynthCondition::gain, 0, 10},
    {"red_gain", &SynthCondition::red_gain, 0, 10},
    {"green_gain", &SynthCondition::green_gain, 0, 10},
    {"blue_gain", &SynthCondition::blue_gain, 0, 10},
    {"gamma", &SynthCondition::gamma, 0.05, 10},
    {"night_lights", &SynthCondition::night_lights, 0, 4},
    {"cloudiness", &SynthCondition::cloudiness, 0, 1},
    {"fog_density", &SynthCondition::fog_density, 0, 1},
    {"fog_level", &SynthCondition::fog_level, 0, 2},
    {"snow_cover", &SynthCondition::snow_cover, 0, 1},
    {"rain_streaks", &SynthCondition::rain_streaks, 0, 5000},
    {"snow_flakes", &SynthCondition::snow_flakes, 0, 5000},
    {"blur_sigma", &SynthCondition::blur_sigma, 0, 20},
    {"noise_sigma", &SynthCondition::noise_sigma, 0, 100},
    {"shift_x_px", &SynthCondition::shift_x_px, -80, 80},
    {"shift_y_px", &SynthCondition::shift_y_px, -60, 60},
    {"scale", &SynthCondition::scale, 0.5, 2},
    {"lateral_m", &SynthCondition::lateral_m, -3, 3},
    {"view_jitter_px", &SynthCondition::view_jitter_px, 0, 20},
    {"occluder_probability", &SynthCondition::occluder_probability, 0, 1},
    {"occluder_max_area", &SynthCondition::occluder_max_area, 0.02, 1},
    {"dark_probability", &SynthCondition::dark_probability, 0, 1},
    {"dark_run_max", &SynthCondition::dark_run_max, 1, 1e6},
};

struct TraversalField {
  const char* name;
  double SynthTraversal::*ptr;
};
const TraversalField kTraversalFields[] = {
    {"start_m", &SynthTraversal::start_m},
    {"end_m", &SynthTraversal::end_m},
    {"spacing_m", &SynthTraversal::spacing_m},
    {"spacing_jitter", &SynthTraversal::spacing_jitter},
    {"stop_probability", &SynthTraversal::stop_probability},
    {"stop_frames_max", &SynthTraversal::stop_frames_max},
    {"fps", &SynthTraversal::fps},
};

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

const char* const kPresetNames[] = {"day",  "dusk", "night",   "fog",
                                    "rain", "snow", "tunnels", "shifted"};

double parse_number(const std::string& text, const std::string& where) {
  const char* b = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(b, &end);
  if (text.empty() || end != b + text.size() || !std::isfinite(v))
    throw make_error(where, "'" + text + "' is not a number");
  return v;
}

std::string traversal_where(const SynthTraversal& t) { return "synth: traversal '" + t.name + "'"; }

void check_range(double v, double lo, double hi, const std::string& where, const char* field) {
  if (!std::isfinite(v) || v < lo || v > hi)
    throw make_error(where, std::string(field) + " must be in [" + fmt_double(lo) + ", " +
                                fmt_double(hi) + "] (got " + fmt_double(v) + ")");
}

double end_of(const SynthTraversal& t, double route_length) {
  return t.end_m < 0 ? route_length : t.end_m;
}

// ---------------------------------------------------------------- files
fs::path make_temp_dir(const fs::path& parent, const std::string& stem) {
  std::string tmpl = (parent / (stem + "XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr)
    throw make_error(tmpl,
                     std::string("cannot create a temporary folder: ") + std::strerror(errno));
  return fs::path(buf.data());
}

void write_text_file(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw make_error(path.string(), "cannot open for writing");
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  f.close();
  if (!f) throw make_error(path.string(), "write failed");
}

std::string frame_file(std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%06zu.png", i);
  return buf;
}

std::string poses_csv(const std::vector<SynthFrame>& frames) {
  std::string s = "frame,timestamp,x,y,route_m,on_route\n";
  char buf[160];
  for (const auto& f : frames) {
    if (f.on_route)
      std::snprintf(buf, sizeof buf, "%zu,%.3f,%.3f,%.3f,%.3f,1\n", f.index, f.timestamp, f.x, f.y,
                    f.route_m);
    else
      std::snprintf(buf, sizeof buf, "%zu,%.3f,%.3f,%.3f,,0\n", f.index, f.timestamp, f.x, f.y);
    s += buf;
  }
  return s;
}

std::string manifest_yaml(const SynthOptions& o,
                          const std::vector<std::vector<SynthFrame>>& plans) {
  std::ostringstream y;
  y << "# seqloc synth: synthetic drives. Layout: <traversal>/frame_NNNNNN.png,\n"
       "# <traversal>/poses.csv (frame,timestamp,x,y,route_m,on_route).\n";
  y << "format: seqloc-synth/1\n";
  y << "seed: " << o.seed << "\n";
  y << "image_size: [" << o.image_size.width << ", " << o.image_size.height << "]\n";
  y << "route_length_m: " << fmt_double(o.route_length_m) << "\n";
  y << "traversals:\n";
  for (std::size_t i = 0; i < o.traversals.size(); ++i) {
    const auto& t = o.traversals[i];
    std::size_t on = 0;
    for (const auto& f : plans[i]) on += f.on_route ? 1 : 0;
    y << "  - name: " << t.name << "\n";
    y << "    preset: " << (t.preset.empty() ? std::string("custom") : t.preset) << "\n";
    y << "    frames: " << plans[i].size() << "\n";
    y << "    frames_on_route: " << on << "\n";
    y << "    start_m: " << fmt_double(t.start_m) << "\n";
    y << "    end_m: " << fmt_double(end_of(t, o.route_length_m)) << "\n";
    for (const auto& f : kTraversalFields)
      if (std::string(f.name) != "start_m" && std::string(f.name) != "end_m")
        y << "    " << f.name << ": " << fmt_double(t.*f.ptr) << "\n";
    y << "    max_frames: " << t.max_frames << "\n";
    y << "    detours:" << (t.detours.empty() ? " []" : "") << "\n";
    for (const auto& d : t.detours)
      y << "      - {at_m: " << fmt_double(d.at_m) << ", length_m: " << fmt_double(d.length_m)
        << ", rejoin_m: " << fmt_double(std::isnan(d.rejoin_m) ? d.at_m : d.rejoin_m)
        << ", end_here: " << (d.end_here ? "true" : "false") << "}\n";
    y << "    condition:\n";
    for (const auto& f : kConditionFields)
      y << "      " << f.name << ": " << fmt_double(t.condition.*f.ptr) << "\n";
  }
  return y.str();
}

// Removes the temporary folders unless the write committed.
struct TempGuard {
  std::vector<fs::path> paths;
  ~TempGuard() {
    for (const auto& p : paths) {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  }
};

}  // namespace

// ================================================================ presets and fields

std::vector<std::string> synth_preset_names() {
  return {std::begin(kPresetNames), std::end(kPresetNames)};
}

SynthCondition synth_preset(const std::string& name) {
  SynthCondition c;
  c.noise_sigma = 2.0;
  c.view_jitter_px = 0.6;
  c.occluder_probability = 0.02;
  if (name == "day") return c;
  if (name == "dusk") {
    c.gain = 0.5;
    c.red_gain = 1.15, c.green_gain = 0.88, c.blue_gain = 0.7;
    c.gamma = 1.1;
    c.night_lights = 0.35;
    c.cloudiness = 0.5;
    c.noise_sigma = 4;
    c.blur_sigma = 0.3;
    c.view_jitter_px = 0.8;
    c.shift_x_px = 2;
    c.lateral_m = 0.3;
    c.occluder_probability = 0.03;
    return c;
  }
  if (name == "night") {
    c.gain = 0.1;
    c.red_gain = 0.85, c.green_gain = 0.9, c.blue_gain = 1.25;
    c.gamma = 1.25;
    c.night_lights = 1.0;
    c.cloudiness = 0.2;
    c.noise_sigma = 7;
    c.blur_sigma = 0.7;
    c.view_jitter_px = 1.0;
    c.shift_x_px = -3;
    c.shift_y_px = 2;
    c.lateral_m = -0.4;
    c.occluder_probability = 0.04;
    return c;
  }
  if (name == "fog") {
    c.gain = 0.85;
    c.red_gain = 0.95, c.green_gain = 0.98, c.blue_gain = 1.03;
    c.fog_density = 0.045;
    c.fog_level = 0.78;
    c.cloudiness = 1.0;
    c.blur_sigma = 0.8;
    c.noise_sigma = 3;
    c.view_jitter_px = 0.7;
    c.shift_y_px = -2;
    c.lateral_m = 0.3;
    return c;
  }
  if (name == "rain") {
    c.gain = 0.55;
    c.red_gain = 0.92, c.green_gain = 0.96, c.blue_gain = 1.05;
    c.gamma = 1.05;
    c.fog_density = 0.012;
    c.fog_level = 0.6;
    c.cloudiness = 1.0;
    c.rain_streaks = 45;
    c.blur_sigma = 1.0;
    c.noise_sigma = 5;
    c.occluder_probability = 0.08;
    c.occluder_max_area = 0.15;
    c.view_jitter_px = 1.2;
    c.shift_x_px = 3;
    c.lateral_m = -0.5;
    return c;
  }
  if (name == "snow") {
    c.gain = 1.05;
    c.red_gain = 0.96, c.green_gain = 0.99, c.blue_gain = 1.06;
    c.snow_cover = 0.85;
    c.snow_flakes = 70;
    c.fog_density = 0.008;
    c.fog_level = 0.85;
    c.cloudiness = 0.9;
    c.blur_sigma = 0.5;
    c.noise_sigma = 3;
    c.view_jitter_px = 0.8;
    c.shift_x_px = -2;
    c.lateral_m = 0.4;
    return c;
  }
  if (name == "tunnels") {
    c.dark_probability = 0.01;
    c.dark_run_max = 12;
    return c;
  }
  if (name == "shifted") {
    c.shift_x_px = 8;
    c.shift_y_px = 5;
    c.scale = 1.1;
    c.lateral_m = 1.2;
    return c;
  }
  throw make_error("synth",
                   "unknown preset '" + name + "' (known: " + join(synth_preset_names()) + ")");
}

SynthTraversal synth_traversal(const std::string& name, const std::string& preset) {
  SynthTraversal t;
  t.name = name;
  t.preset = preset;
  t.condition = synth_preset(preset);
  return t;
}

SynthTraversal parse_synth_traversal(const std::string& spec) {
  const std::string where = "synth: traversal spec '" + spec + "'";
  std::string rest = spec, name, range;
  if (auto eq = rest.find('='); eq != std::string::npos) {
    name = rest.substr(0, eq);
    rest = rest.substr(eq + 1);
    if (name.empty()) throw make_error(where, "empty name before '='");
  }
  if (auto at = rest.find('@'); at != std::string::npos) {
    range = rest.substr(at + 1);
    rest = rest.substr(0, at);
  }
  if (rest.empty()) throw make_error(where, "no preset (expected [NAME=]PRESET[@START:END])");
  SynthCondition cond;
  try {
    cond = synth_preset(rest);
  } catch (const Error& e) {
    throw make_error(where, e.what());
  }
  SynthTraversal t;
  t.name = name.empty() ? rest : name;
  t.preset = rest;
  t.condition = cond;
  if (!range.empty() || spec.find('@') != std::string::npos) {
    const auto colon = range.find(':');
    if (colon == std::string::npos)
      throw make_error(where, "range '" + range + "' is not START:END (END may be empty)");
    t.start_m = parse_number(range.substr(0, colon), where + " start");
    const std::string e = range.substr(colon + 1);
    if (!e.empty()) t.end_m = parse_number(e, where + " end");
  }
  return t;
}

std::vector<std::string> synth_field_names() {
  std::vector<std::string> v;
  for (const auto& f : kConditionFields) v.push_back(f.name);
  for (const auto& f : kTraversalFields) v.push_back(f.name);
  v.push_back("max_frames");
  return v;
}

void set_synth_field(SynthTraversal& t, const std::string& field, double value) {
  for (const auto& f : kConditionFields)
    if (field == f.name) {
      t.condition.*f.ptr = value;
      return;
    }
  for (const auto& f : kTraversalFields)
    if (field == f.name) {
      t.*f.ptr = value;
      return;
    }
  if (field == "max_frames") {
    if (!(value >= 0 && value <= 1e9) || value != std::floor(value))
      throw make_error(traversal_where(t),
                       "max_frames must be a whole number >= 0 (got " + fmt_double(value) + ")");
    t.max_frames = static_cast<std::size_t>(value);
    return;
  }
  throw make_error(traversal_where(t),
                   "unknown field '" + field + "' (known: " + join(synth_field_names()) + ")");
}

void validate_synth_options(const SynthOptions& o) {
  const std::string where = "synth";
  if (o.image_size.width < 16 || o.image_size.height < 16 || o.image_size.width > 4096 ||
      o.image_size.height > 4096)
    throw make_error(where, "image size " + std::to_string(o.image_size.width) + "x" +
                                std::to_string(o.image_size.height) +
                                " out of range (16..4096 per side)");
  check_range(o.route_length_m, 10, 1e6, where, "route_length_m");
  check_range(o.png_compression, 0, 9, where, "png_compression");
  check_range(o.threads, 0, 256, where, "threads");
  if (o.traversals.empty()) throw make_error(where, "no traversals");
  for (std::size_t i = 0; i < o.traversals.size(); ++i) {
    const auto& t = o.traversals[i];
    if (t.name.empty()) throw make_error(where, "traversal " + std::to_string(i) + " has no name");
    const bool ok_chars = std::all_of(t.name.begin(), t.name.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
    });
    if (!ok_chars || t.name[0] == '.')
      throw make_error(traversal_where(t),
                       "a name may use letters, digits, '_', '-' and '.' and must not start "
                       "with '.'");
    for (std::size_t j = 0; j < i; ++j)
      if (o.traversals[j].name == t.name)
        throw make_error(traversal_where(t), "the name is used twice");
    const std::string tw = traversal_where(t);
    for (const auto& f : kConditionFields) check_range(t.condition.*f.ptr, f.lo, f.hi, tw, f.name);
    const double end = end_of(t, o.route_length_m);
    check_range(t.start_m, 0, o.route_length_m, tw, "start_m");
    if (!std::isfinite(t.end_m) || end > o.route_length_m || end <= t.start_m)
      throw make_error(tw, "end_m must be after start_m (" + fmt_double(t.start_m) +
                               ") and at most the route length " + fmt_double(o.route_length_m) +
                               " (got " + fmt_double(t.end_m) + ")");
    check_range(t.spacing_m, 0.05, 100, tw, "spacing_m");
    check_range(t.spacing_jitter, 0, 1, tw, "spacing_jitter");
    check_range(t.stop_probability, 0, 1, tw, "stop_probability");
    check_range(t.stop_frames_max, 1, 1e5, tw, "stop_frames_max");
    check_range(t.fps, 0.01, 1000, tw, "fps");
    if ((end - t.start_m) / t.spacing_m > 5e7)
      throw make_error(tw, "more than 50 million frames; use a larger spacing_m");
    for (const auto& d : t.detours) {
      check_range(d.at_m, t.start_m, end, tw, "detour at_m");
      check_range(d.length_m, 1, 1e5, tw, "detour length_m");
      if (!std::isnan(d.rejoin_m)) check_range(d.rejoin_m, d.at_m, end, tw, "detour rejoin_m");
    }
  }
}

// ================================================================ route

SynthRoute::SynthRoute(std::uint64_t seed, double length_m) : length_m_(length_m), step_m_(0.5) {
  if (!(length_m > 0) || !std::isfinite(length_m))
    throw make_error("synth route", "length must be positive (got " + fmt_double(length_m) + ")");
  Rng r(hash2(seed, 0x20A7E));
  // Heading = theta0 + sum of three sines. The amplitudes add up to less than 90
  // degrees, so the route always advances along theta0: it bends but never crosses
  // or comes back to itself.
  const double theta0 = r.uniform(0, 2 * kPi);
  const double lambda[3] = {r.uniform(500, 900), r.uniform(180, 320), r.uniform(70, 130)};
  const double amp[3] = {r.uniform(0.5, 0.85), r.uniform(0.25, 0.42), r.uniform(0.08, 0.2)};
  const double phase[3] = {r.uniform(0, 2 * kPi), r.uniform(0, 2 * kPi), r.uniform(0, 2 * kPi)};
  auto heading = [&](double s) {
    double th = theta0;
    for (int k = 0; k < 3; ++k) th += amp[k] * std::sin(2 * kPi * s / lambda[k] + phase[k]);
    return th;
  };
  const auto n = static_cast<std::size_t>(std::ceil(length_m / step_m_)) + 2;
  points_.resize(n);
  points_[0] = {0, 0};
  for (std::size_t i = 1; i < n; ++i) {
    const double th = heading((static_cast<double>(i) - 0.5) * step_m_);
    points_[i] = points_[i - 1] + cv::Point2d(std::cos(th), std::sin(th)) * step_m_;
  }
}

cv::Point2d SynthRoute::position(double s) const {
  s = std::clamp(s, 0.0, length_m_);
  const double f = s / step_m_;
  const auto i = std::min(points_.size() - 2, static_cast<std::size_t>(f));
  const double t = f - static_cast<double>(i);
  return points_[i] * (1 - t) + points_[i + 1] * t;
}

cv::Point2d SynthRoute::direction(double s) const {
  s = std::clamp(s, 0.0, length_m_);
  const auto i = std::min(points_.size() - 2, static_cast<std::size_t>(s / step_m_));
  const cv::Point2d d = points_[i + 1] - points_[i];
  return d / std::hypot(d.x, d.y);
}

// ================================================================ rendering

cv::Mat render_synth_frame(std::uint64_t world_seed, const SynthShot& shot,
                           const SynthCondition& cond, cv::Size size) {
  if (size.width < 16 || size.height < 16 || size.width > 4096 || size.height > 4096)
    throw make_error("synth render", "image size " + std::to_string(size.width) + "x" +
                                         std::to_string(size.height) + " out of range");
  const int W = size.width, H = size.height;
  const double px = W / 160.0;  // reference pixels -> pixels
  Rng fr(hash2(shot.frame_seed, 0xF2A3E));

  Scene scene;
  scene.cond = &cond;
  scene.snow = cond.snow_cover;
  const std::uint64_t world = hash2(world_seed, 0x3091D);
  scene.salt =
      shot.off_route ? hash3(world, 0xD7, static_cast<std::uint64_t>(shot.detour_index)) : world;
  const std::uint64_t salt = scene.salt;

  const double jx = fr.normal() * cond.view_jitter_px * px;
  const double jy = fr.normal() * cond.view_jitter_px * px;
  const double f = cond.scale * (W * 0.5) / std::tan(kHalfFov);
  const double cx = W * 0.5 + cond.shift_x_px * px + jx;
  const double cy = H * kHorizon + cond.shift_y_px * px + jy;
  const double p = cond.lateral_m;
  const double s = shot.place_m;
  const double dn = kNearD - p, dl = kLowD - p, db = kBldD - p, dk = kBackD - p, dh = kHillD - p;

  const Rgb cast{cond.red_gain, cond.green_gain, cond.blue_gain};
  const Rgb light = cast * cond.gain;
  const Rgb fog_col = light * cond.fog_level;
  const double lights = cond.night_lights;

  // Sky: fixed to the camera (infinitely far), clouds from the traversal's sky seed.
  const std::uint64_t sky_salt = hash2(shot.sky_seed, 0x5C1);
  const double sky_ox = unit(hash2(sky_salt, 1)) * 1000.0;
  const double cloud_threshold = 0.1 + 0.8 * (1.0 - cond.cloudiness);

  auto near_make = [&](std::int64_t c) { return near_object(salt + 1, c); };
  auto low_make = [&](std::int64_t c) { return low_object(salt + 2, c); };
  auto bld_make = [&](std::int64_t c) { return building(salt + 3, c, kBldCell, 5, 18, 0.72); };
  auto back_make = [&](std::int64_t c) { return building(salt + 4, c, kBackCell, 10, 45, 0.55); };
  CellCache<NearObject, decltype(near_make)> near_cache;
  CellCache<LowObject, decltype(low_make)> low_cache;
  CellCache<Building, decltype(bld_make)> bld_cache;
  CellCache<Building, decltype(back_make)> back_cache;

  // Street lamps near the view light their surroundings by night (night_lights).
  struct Lamp {
    double u, h;
  };
  std::vector<Lamp> lamps;
  if (lights > 0) {
    const double reach = 12.0;  // metres of lamp light around the visible near range
    const double r0 = (0.5 - cx) / f, r1 = (W - 0.5 - cx) / f;
    const double dmax = kBldD + 2.0;
    const double ulo = s - r1 * dmax - reach, uhi = s - r0 * dmax + reach;
    for (std::int64_t c = ifloor(std::min(ulo, uhi) / kNearCell);
         c <= ifloor(std::max(ulo, uhi) / kNearCell); ++c) {
      const NearObject o = near_object(salt + 1, c);
      if (o.type == kLamp) lamps.push_back({o.c, o.h});
    }
  }
  const Rgb lamp_col = Rgb{1.0, 0.82, 0.55} * (1.6 * lights);
  // Light at a world point (u along the route, w from the route, z height).
  auto lamp_light = [&](double u, double w, double z) {
    double l = 0;
    for (const Lamp& L : lamps) {
      const double du = u - L.u, dw = w - kNearD, dz = z - L.h;
      l += L.h * L.h / (du * du + dw * dw + dz * dz + 4.0);
    }
    return l;
  };

  thread_local Image3 im;
  im.w = W;
  im.h = H;
  im.px.resize(static_cast<std::size_t>(W) * H * 3);

  for (int x = 0; x < W; ++x) {
    const double xi = x + 0.5 - cx;  // + = right = behind (the camera looks right)
    const double ray = xi / f;
    const double un = s - ray * dn, ul = s - ray * dl, ub = s - ray * db, uk = s - ray * dk;
    const double uh = s - ray * dh;
    const NearObject& no = near_cache.get(ifloor(un / kNearCell), near_make);
    const LowObject& lo = low_cache.get(ifloor(ul / kLowCell), low_make);
    const Building& bo = bld_cache.get(ifloor(ub / kBldCell), bld_make);
    const Building& ko = back_cache.get(ifloor(uk / kBackCell), back_make);
    const double htop = scene.hill_top(uh);
    for (int y = 0; y < H; ++y) {
      const double yi = y + 0.5 - cy;  // + = below the horizon
      const double slope = yi / f;
      const double dg = yi > 0 ? kCamHeight / slope : kInf;
      Shade sh;
      double depth = kInf, hu = 0, hz = 0;  // the hit: camera depth, along-track, height
      bool sky = false;
      auto ground = [&] {
        depth = dg;
        hu = s - ray * dg;
        hz = 0;
        scene.ground_shade(hu, dg + p, sh);
      };
      auto at = [&](double d, double u) {
        depth = d;
        hu = u;
        hz = kCamHeight - slope * d;
        return hz;
      };
      if (dg <= dn) {
        ground();
      } else if (scene.near_hit(no, un, at(dn, un), sh)) {
      } else if (dg <= dl) {
        ground();
      } else if (scene.low_hit(lo, ul, at(dl, ul), sh)) {
      } else if (dg <= db) {
        ground();
      } else if (scene.building_hit(bo, ub, at(db, ub), sh, true)) {
      } else if (dg <= dk) {
        ground();
      } else if (scene.building_hit(ko, uk, at(dk, uk), sh, false)) {
        sh.albedo = mix(sh.albedo, Rgb{0.5, 0.55, 0.62}, 0.2);
      } else if (dg <= dh) {
        ground();
      } else if (at(dh, uh) < htop) {
        scene.hill_shade(uh, hz, sh);
      } else {
        sky = true;
      }
      Rgb c;
      if (sky) {
        const double elev = -slope;
        const double t = clamp01(elev / 0.6);
        Rgb base = mix(Rgb{0.78, 0.84, 0.90}, Rgb{0.32, 0.52, 0.85}, t);
        const double n = fbm(ray * 2.5 + sky_ox, elev * 6.0, sky_salt, 3);
        const double cl = smoothstep(cloud_threshold, cloud_threshold + 0.25, n);
        base = mix(base, Rgb{0.9, 0.9, 0.92} * (0.8 + 0.2 * n), cl);
        c = base * light;
        if (cond.fog_density > 0) {
          const double keep = std::exp(-300.0 * cond.fog_density);
          c = c * keep + fog_col * (1.0 - keep);
        }
      } else {
        c = sh.albedo * light + sh.emissive * lights;
        if (!lamps.empty() && depth < kBackD)
          c = c + sh.albedo * lamp_col * lamp_light(hu, depth + p, hz);
        if (cond.fog_density > 0) {
          const double keep = std::exp(-depth * cond.fog_density);
          c = c * keep + fog_col * (1.0 - keep);
        }
      }
      float* o = im.at(x, y);
      o[0] = static_cast<float>(c.r);
      o[1] = static_cast<float>(c.g);
      o[2] = static_cast<float>(c.b);
    }
  }

  // Occluders: vehicles (wide boxes from the bottom edge) and passers-by (blobs).
  if (fr.uniform() < cond.occluder_probability) {
    const int n = 1 + fr.below(3);
    for (int i = 0; i < n; ++i) {
      const double area = fr.uniform(0.02, cond.occluder_max_area) * W * H;
      const Rgb col =
          Rgb{fr.uniform(0.05, 0.6), fr.uniform(0.05, 0.6), fr.uniform(0.05, 0.6)} * light;
      if (fr.uniform() < 0.5) {
        const double aspect = fr.uniform(1.3, 3.0);
        const double w = std::sqrt(area * aspect), h = area / w;
        const double x0 = fr.uniform(-0.3 * w, W - 0.7 * w);
        const double y1 = H - fr.uniform(0, 0.15 * H);
        fill_rect(im, x0, y1 - h, x0 + w, y1, col);
      } else {
        const double aspect = fr.uniform(0.35, 0.7);
        const double rx = std::sqrt(area * aspect / kPi), ry = rx / aspect;
        fill_ellipse(im, fr.uniform(0, W), fr.uniform(H * 0.4, H), rx, ry, col, 1.0);
      }
    }
  }
  // Precipitation.
  if (cond.rain_streaks > 0) {
    const int n = static_cast<int>(std::lround(cond.rain_streaks * fr.uniform(0.8, 1.2)));
    const Rgb col = Rgb{0.8, 0.82, 0.86} * std::max(cond.gain, 0.3);
    for (int i = 0; i < n; ++i) {
      const double x0 = fr.uniform(0, W), y0 = fr.uniform(0, H);
      const double len = fr.uniform(6, 14) * px;
      const double dx = 0.18 + 0.05 * fr.normal();
      for (int k = 0; k < static_cast<int>(len); ++k)
        blend(im, static_cast<int>(x0 + dx * k), static_cast<int>(y0 + k), col, 0.35);
    }
  }
  if (cond.snow_flakes > 0) {
    const int n = static_cast<int>(std::lround(cond.snow_flakes * fr.uniform(0.8, 1.2)));
    const Rgb col = Rgb{0.95, 0.95, 0.97} * std::max(cond.gain, 0.25);
    for (int i = 0; i < n; ++i) {
      const double r = fr.uniform(0.5, 1.6) * px;
      fill_ellipse(im, fr.uniform(0, W), fr.uniform(0, H), r, r, col, 0.85);
    }
  }
  if (shot.dark)
    for (auto& v : im.px) v *= 0.02f;
  gaussian_blur(im, std::sqrt(0.25 + cond.blur_sigma * cond.blur_sigma) * px);

  // Tone curve (gamma through a table), sensor noise, quantisation; BGR out.
  constexpr int kLut = 1024;
  float lut[kLut + 2];
  for (int i = 0; i <= kLut + 1; ++i)
    lut[i] = static_cast<float>(255.0 * std::pow(std::min(1.0, i / double(kLut)), cond.gamma));
  const auto sigma = static_cast<float>(cond.noise_sigma);
  cv::Mat out(H, W, CV_8UC3);
  for (int y = 0; y < H; ++y) {
    auto* row = out.ptr<unsigned char>(y);
    for (int x = 0; x < W; ++x) {
      const float* v = im.at(x, y);
      for (int ch = 0; ch < 3; ++ch) {
        const float t = std::clamp(v[2 - ch], 0.f, 1.f) * kLut;
        const int i = static_cast<int>(t);
        float g = lut[i] + (lut[i + 1] - lut[i]) * (t - static_cast<float>(i));
        if (sigma > 0) g += sigma * fr.fast_normal();
        row[3 * x + ch] = static_cast<unsigned char>(std::clamp(g, 0.f, 255.f) + 0.5f);
      }
    }
  }
  return out;
}

// ================================================================ planning

std::vector<SynthFrame> plan_synth_traversal(const SynthOptions& o, std::size_t index) {
  validate_synth_options(o);
  if (index >= o.traversals.size())
    throw make_error("synth", "no traversal " + std::to_string(index) + " (there are " +
                                  std::to_string(o.traversals.size()) + ")");
  const SynthTraversal& t = o.traversals[index];
  const SynthRoute route(o.seed, o.route_length_m);
  const std::uint64_t tseed = hash3(o.seed, 0x7A5E, hash_string(t.name));
  const std::uint64_t sky_seed = hash2(tseed, 0x5C7);
  Rng rng(tseed);
  const double end = end_of(t, o.route_length_m);
  auto detours = t.detours;
  std::stable_sort(detours.begin(), detours.end(),
                   [](const SynthDetour& a, const SynthDetour& b) { return a.at_m < b.at_m; });

  std::vector<SynthFrame> frames;
  double dark_left = 0;
  auto full = [&] { return t.max_frames > 0 && frames.size() >= t.max_frames; };
  auto emit = [&](SynthFrame fr) {
    fr.index = frames.size();
    fr.timestamp = static_cast<double>(fr.index) / t.fps;
    if (dark_left <= 0 && rng.uniform() < t.condition.dark_probability)
      dark_left = 1 + std::floor(rng.uniform() * t.condition.dark_run_max);
    fr.shot.dark = dark_left > 0;
    if (dark_left > 0) dark_left -= 1;
    fr.shot.frame_seed = hash3(tseed, 0xF7, fr.index);
    fr.shot.sky_seed = sky_seed;
    frames.push_back(fr);
  };
  // One frame and maybe a stop after it.
  auto emit_with_stop = [&](const SynthFrame& fr) {
    emit(fr);
    if (rng.uniform() < t.stop_probability) {
      const int k = 1 + static_cast<int>(std::floor(rng.uniform() * t.stop_frames_max));
      SynthFrame again = fr;
      again.stopped = true;
      for (int i = 0; i < k && !full(); ++i) emit(again);
    }
  };
  auto step = [&] {
    const double d = t.spacing_m * (1.0 + t.spacing_jitter * rng.normal());
    return std::clamp(d, 0.2 * t.spacing_m, 3.0 * t.spacing_m);
  };
  auto on_route = [&](double s) {
    SynthFrame fr;
    const cv::Point2d pos = route.position(s);
    fr.x = pos.x;
    fr.y = pos.y;
    fr.route_m = s;
    fr.on_route = true;
    fr.shot.place_m = s;
    return fr;
  };

  double s = t.start_m;
  std::size_t next_detour = 0;
  while (!full() && s <= end) {
    emit_with_stop(on_route(s));
    const double next = s + step();
    if (next_detour < detours.size() && detours[next_detour].at_m <= next) {
      const SynthDetour& d = detours[next_detour];
      const double rejoin = std::isnan(d.rejoin_m) ? d.at_m : d.rejoin_m;
      const cv::Point2d a = route.position(d.at_m), b = route.position(rejoin);
      const cv::Point2d ta = route.direction(d.at_m);
      const cv::Point2d na(-ta.y, ta.x);  // away from the scenery side
      const double chord = std::hypot(b.x - a.x, b.y - a.y);
      double dist = std::max(0.0, next - d.at_m);
      while (!full() && dist < d.length_m) {
        const double u = dist / d.length_m;
        cv::Point2d pos;
        if (d.end_here) {
          pos = a + (na + ta) * (0.7 * dist);
        } else if (chord < 0.3 * d.length_m) {  // a loop back to (about) the same place
          const double r = d.length_m / (2 * kPi);
          pos = a + (b - a) * u + na * (r * (1 - std::cos(2 * kPi * u))) +
                ta * (r * std::sin(2 * kPi * u));
        } else {
          const double bulge =
              std::sqrt(std::max(0.0, d.length_m * d.length_m - chord * chord)) / 2;
          pos = a + (b - a) * u + na * (bulge * std::sin(kPi * u));
        }
        SynthFrame fr;
        fr.x = pos.x;
        fr.y = pos.y;
        fr.on_route = false;
        fr.shot.place_m = dist;
        fr.shot.off_route = true;
        fr.shot.detour_index = static_cast<int>(next_detour);
        emit_with_stop(fr);
        dist += step();
      }
      if (d.end_here) break;
      s = rejoin + (dist - d.length_m);
      ++next_detour;
    } else {
      s = next;
    }
  }
  return frames;
}

// ================================================================ writing

SynthResult write_synth_drives(const std::string& out_dir, const SynthOptions& o,
                               const SynthProgressFn& progress) {
  validate_synth_options(o);
  if (out_dir.empty()) throw make_error("synth", "no output folder");
  const fs::path out(out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw make_error(out_dir, "cannot create the output folder" + (ec ? ": " + ec.message() : ""));

  auto check_target = [&](const fs::path& final_dir) {
    if (!fs::exists(final_dir)) return;
    if (!fs::is_directory(final_dir))
      throw make_error(final_dir.string(), "exists and is not a folder");
    if (!fs::is_empty(final_dir) && !o.overwrite)
      throw make_error(final_dir.string(),
                       "already exists and is not empty (use --force to replace it)");
  };
  for (const auto& t : o.traversals) check_target(out / t.name);

  std::vector<std::vector<SynthFrame>> plans;
  std::size_t total = 0;
  for (std::size_t i = 0; i < o.traversals.size(); ++i) {
    plans.push_back(plan_synth_traversal(o, i));
    total += plans.back().size();
  }

  const int threads =
      o.threads > 0 ? o.threads
                    : static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 16u));
  TempGuard guard;
  std::vector<fs::path> tmp_dirs;
  const std::vector<int> png_params{cv::IMWRITE_PNG_COMPRESSION, o.png_compression};
  std::size_t done = 0;
  for (std::size_t i = 0; i < o.traversals.size(); ++i) {
    const SynthTraversal& t = o.traversals[i];
    const fs::path tmp = make_temp_dir(out, "." + t.name + ".tmp-");
    guard.paths.push_back(tmp);
    tmp_dirs.push_back(tmp);
    auto& frames = plans[i];
    auto work = [&](std::size_t j) {
      const cv::Mat img = render_synth_frame(o.seed, frames[j].shot, t.condition, o.image_size);
      const fs::path file = tmp / frame_file(frames[j].index);
      bool ok = false;
      try {
        ok = cv::imwrite(file.string(), img, png_params);
      } catch (const cv::Exception& e) {
        throw make_error(file.string(), std::string("cannot write PNG: ") + e.what());
      }
      if (!ok) throw make_error(file.string(), "cannot write PNG");
    };
    // Frames are independent: a chunk is shared out among the threads, then the
    // progress callback runs for each frame of it, in order, on this thread.
    const std::size_t chunk = threads == 1 ? 1 : 8 * static_cast<std::size_t>(threads);
    for (std::size_t b = 0; b < frames.size(); b += chunk) {
      const std::size_t e = std::min(frames.size(), b + chunk);
      ParallelOptions po;
      po.threads = static_cast<unsigned>(threads);
      parallel_for_index(e - b, [&](std::size_t k) { work(b + k); }, po);
      for (std::size_t j = b; j < e; ++j) {
        frames[j].path = (out / t.name / frame_file(frames[j].index)).string();
        ++done;
        if (progress) progress({i, o.traversals.size(), t.name, j + 1, frames.size(), done, total});
      }
    }
    write_text_file(tmp / "poses.csv", poses_csv(frames));
  }

  // Commit: every traversal rendered; move them into place.
  for (std::size_t i = 0; i < o.traversals.size(); ++i) {
    const fs::path final_dir = out / o.traversals[i].name;
    check_target(final_dir);  // may have appeared meanwhile
    if (fs::exists(final_dir)) {
      if (fs::is_empty(final_dir)) {
        fs::remove(final_dir, ec);
      } else {
        const fs::path old = make_temp_dir(out, "." + o.traversals[i].name + ".old-");
        guard.paths.push_back(old);
        fs::rename(final_dir, old, ec);  // onto the empty temporary folder
        if (ec) throw make_error(final_dir.string(), "cannot move away: " + ec.message());
      }
    }
    fs::rename(tmp_dirs[i], final_dir, ec);
    if (ec) throw make_error(final_dir.string(), "cannot move into place: " + ec.message());
    guard.paths.erase(std::find(guard.paths.begin(), guard.paths.end(), tmp_dirs[i]));
  }

  const fs::path manifest = out / "synth.yaml";
  {
    std::string tmpl = (out / ".synth.yaml.tmp-XXXXXX").string();
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    const int fd = mkstemp(buf.data());
    if (fd < 0) throw make_error(tmpl, std::string("cannot create: ") + std::strerror(errno));
    close(fd);
    const fs::path tmp(buf.data());
    guard.paths.push_back(tmp);
    write_text_file(tmp, manifest_yaml(o, plans));
    fs::rename(tmp, manifest, ec);
    if (ec) throw make_error(manifest.string(), "cannot move into place: " + ec.message());
    guard.paths.pop_back();
  }

  SynthResult r;
  r.out_dir = out_dir;
  r.manifest = manifest.string();
  r.frames = total;
  for (std::size_t i = 0; i < o.traversals.size(); ++i)
    r.traversals.push_back(
        {o.traversals[i].name, (out / o.traversals[i].name).string(), std::move(plans[i])});
  return r;
}

std::vector<SynthFrame> read_synth_poses(const std::string& path) {
  CsvReader csv(path);  // regular files only; "<path>: cannot open the file"
  std::vector<std::string_view> f;
  if (!csv.next(f) || csv.line() != 1 || join_fields(f) != "frame,timestamp,x,y,route_m,on_route")
    throw make_error(path, "line 1: expected the header frame,timestamp,x,y,route_m,on_route");
  const fs::path dir = fs::path(path).parent_path();
  std::vector<SynthFrame> frames;
  while (csv.next(f)) {
    const std::vector<std::string> cells(f.begin(), f.end());
    const std::string where = path + ": line " + std::to_string(csv.line());
    if (cells.size() != 6)
      throw make_error(where, "expected 6 fields, got " + std::to_string(cells.size()));
    SynthFrame fr;
    const double idx = parse_number(cells[0], where + " frame");
    if (idx < 0 || idx != std::floor(idx)) throw make_error(where, "frame must be a whole number");
    fr.index = static_cast<std::size_t>(idx);
    fr.timestamp = parse_number(cells[1], where + " timestamp");
    fr.x = parse_number(cells[2], where + " x");
    fr.y = parse_number(cells[3], where + " y");
    if (cells[5] != "0" && cells[5] != "1") throw make_error(where, "on_route must be 0 or 1");
    fr.on_route = cells[5] == "1";
    if (fr.on_route)
      fr.route_m = parse_number(cells[4], where + " route_m");
    else if (!cells[4].empty())
      throw make_error(where, "route_m must be empty off route");
    fr.path = (dir / frame_file(fr.index)).string();
    frames.push_back(fr);
  }
  return frames;
}

std::vector<std::vector<std::size_t>> synth_ground_truth(const std::vector<SynthFrame>& query,
                                                         const std::vector<SynthFrame>& map,
                                                         double radius_m, SynthMatchBy by) {
  if (!(radius_m >= 0)) throw make_error("synth ground truth", "radius must be >= 0");
  auto key = [&](const SynthFrame& f) { return by == SynthMatchBy::RouteM ? f.route_m : f.x; };
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < map.size(); ++i)
    if (map[i].on_route) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return key(map[a]) < key(map[b]) || (key(map[a]) == key(map[b]) && a < b);
  });
  std::vector<std::vector<std::size_t>> out(query.size());
  for (std::size_t q = 0; q < query.size(); ++q) {
    const SynthFrame& f = query[q];
    if (!f.on_route) continue;
    const double k = key(f);
    auto it = std::lower_bound(order.begin(), order.end(), k - radius_m,
                               [&](std::size_t i, double v) { return key(map[i]) < v; });
    for (; it != order.end() && key(map[*it]) <= k + radius_m; ++it) {
      const SynthFrame& m = map[*it];
      if (by == SynthMatchBy::XY && std::hypot(m.x - f.x, m.y - f.y) > radius_m) continue;
      out[q].push_back(*it);
    }
    std::sort(out[q].begin(), out[q].end());
  }
  return out;
}

}  // namespace seqloc
