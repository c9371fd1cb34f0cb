// `seqloc synth`: renders synthetic drives (synth/synth.hpp) so that tests and the
// README's default run need no downloaded data; `seqloc synth matrix` writes a synthetic
// similarity matrix with speed changes and a detour (synth/synth_matrix.hpp).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "apps/command_registry.hpp"
#include "io/error.hpp"
#include "synth/synth.hpp"
#include "synth/synth_matrix.hpp"

namespace {

struct SynthArgs {
  std::string out;
  std::uint64_t seed = 1;
  std::string traversals = "day,dusk,night";
  std::size_t frames = 0;
  double route_length = 0;
  bool frames_given = false, length_given = false;
  std::string size = "160x120";
  double spacing = 0;
  std::vector<std::string> sets;
  std::vector<std::string> detours;
  int threads = 0;
  bool force = false;
  bool list = false;
};

const char* const kFooter = R"(
Traversal specs (--traversals, comma separated): [NAME=]PRESET[@START:END]
  e.g. "map=day,q=night@400:900,fog@300:" (END empty: the route's end).
Overrides (--set, repeatable): [NAME.]FIELD=VALUE, NAME defaults to all traversals,
  e.g. --set night.noise_sigma=12 --set spacing_m=2. `--list-presets` shows the fields.
Detours (--detour, repeatable): NAME@AT:LENGTH[:REJOIN|:end] leaves the route at AT m,
  drives LENGTH m through off-route scenery (no ground truth), rejoins at REJOIN
  (default AT) or, with "end", ends there.

Output layout:
  OUT/<traversal>/frame_000000.png ...  colour PNG, one per frame
  OUT/<traversal>/poses.csv             frame,timestamp,x,y,route_m,on_route
                                        (x,y metres; route_m = arc length along the
                                        route, empty off route; on_route 1/0)
  OUT/synth.yaml                        seed, size, route length, conditions
Each traversal is rendered into OUT/.<name>.tmp-XXXXXX and renamed when all are done;
an existing non-empty OUT/<name> is refused unless --force. The same seed and options
give byte-identical files.)";

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      parts.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

double number(const std::string& text, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v))
    throw seqloc::Error(what + ": '" + text + "' is not a number");
  return v;
}

cv::Size parse_size(const std::string& s) {
  const auto x = s.find('x');
  auto digits = [](const std::string& t) {
    return !t.empty() && t.size() < 6 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  if (x == std::string::npos || !digits(s.substr(0, x)) || !digits(s.substr(x + 1)))
    throw seqloc::Error("--size: '" + s + "' is not WIDTHxHEIGHT (e.g. 160x120)");
  return {std::stoi(s.substr(0, x)), std::stoi(s.substr(x + 1))};
}

seqloc::SynthTraversal* find(std::vector<seqloc::SynthTraversal>& ts, const std::string& name,
                             const std::string& what) {
  for (auto& t : ts)
    if (t.name == name) return &t;
  std::string known;
  for (const auto& t : ts) known += (known.empty() ? "" : ", ") + t.name;
  throw seqloc::Error(what + ": no traversal '" + name + "' (traversals: " + known + ")");
}

void list_presets() {
  std::cout << "presets:";
  for (const auto& p : seqloc::synth_preset_names()) std::cout << " " << p;
  std::cout << "\nfields (--set [NAME.]FIELD=VALUE):";
  for (const auto& f : seqloc::synth_field_names()) std::cout << " " << f;
  std::cout << "\n";
}

void run(const SynthArgs& a) {
  if (a.list) {
    list_presets();
    return;
  }
  if (a.out.empty()) throw seqloc::Error("--out is required");
  seqloc::SynthOptions o;
  o.seed = a.seed;
  o.image_size = parse_size(a.size);
  o.overwrite = a.force;
  o.threads = a.threads;
  for (const auto& spec : split(a.traversals, ',')) {
    if (spec.empty()) throw seqloc::Error("--traversals: empty entry in '" + a.traversals + "'");
    o.traversals.push_back(seqloc::parse_synth_traversal(spec));
  }
  if (a.spacing > 0)
    for (auto& t : o.traversals) t.spacing_m = a.spacing;
  for (const auto& s : a.sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw seqloc::Error("--set: '" + s + "' is not [NAME.]FIELD=VALUE");
    std::string key = s.substr(0, eq);
    const double value = number(s.substr(eq + 1), "--set " + key);
    const auto dot = key.rfind('.');
    if (dot == std::string::npos || key.substr(0, dot) == "*") {
      for (auto& t : o.traversals)
        seqloc::set_synth_field(t, dot == std::string::npos ? key : key.substr(dot + 1), value);
    } else {
      seqloc::set_synth_field(*find(o.traversals, key.substr(0, dot), "--set " + key),
                              key.substr(dot + 1), value);
    }
  }
  for (const auto& d : a.detours) {
    const auto at = d.find('@');
    const std::string what = "--detour " + d;
    if (at == std::string::npos)
      throw seqloc::Error(what + ": expected NAME@AT:LENGTH[:REJOIN|:end]");
    auto* t = find(o.traversals, d.substr(0, at), what);
    const auto parts = split(d.substr(at + 1), ':');
    if (parts.size() < 2 || parts.size() > 3)
      throw seqloc::Error(what + ": expected NAME@AT:LENGTH[:REJOIN|:end]");
    seqloc::SynthDetour det;
    det.at_m = number(parts[0], what + " AT");
    det.length_m = number(parts[1], what + " LENGTH");
    if (parts.size() == 3) {
      if (parts[2] == "end")
        det.end_here = true;
      else
        det.rejoin_m = number(parts[2], what + " REJOIN");
    }
    t->detours.push_back(det);
  }
  // Given but unusable values are errors, not a silent fall back to the default route.
  if (a.frames_given && a.frames == 0) throw seqloc::Error("--frames 0: expected at least 1 frame");
  if (a.length_given && !(a.route_length > 0 && std::isfinite(a.route_length)))
    throw seqloc::Error("--route-length " + std::to_string(a.route_length) +
                ": expected a finite length in metres > 0");
  if (a.frames > 0) {
    // Frames per full traversal: a route just long enough (spacing jitter aside), and
    // a cap, so that a full traversal has exactly N frames and covers about all of it.
    double spacing = 0;
    for (const auto& t : o.traversals) spacing = std::max(spacing, t.spacing_m);
    o.route_length_m =
        std::max(10.0, static_cast<double>(a.frames) * spacing * 1.02 + 2.0 * spacing);
    for (auto& t : o.traversals)
      if (t.max_frames == 0) t.max_frames = a.frames;
  } else if (a.route_length > 0) {
    o.route_length_m = a.route_length;
  }

  const bool tty = isatty(fileno(stderr)) != 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t last_percent = 101;
  auto progress = [&](const seqloc::SynthProgress& p) {
    if (!tty) return;
    const std::size_t percent = 100 * p.frames_done / std::max<std::size_t>(1, p.frames_total);
    if (percent == last_percent && p.frames_done != p.frames_total) return;
    last_percent = percent;
    std::fprintf(stderr, "\rsynth: %s %zu/%zu  (%zu/%zu frames, %zu%%)   ", p.name.c_str(), p.frame,
                 p.frames, p.frames_done, p.frames_total, percent);
    if (p.frames_done == p.frames_total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  };
  const seqloc::SynthResult r = seqloc::write_synth_drives(a.out, o, progress);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf(
      "wrote %zu traversal%s, %zu frames of %dx%d to %s (seed %llu, route %.0f m, %.1f s)\n",
      r.traversals.size(), r.traversals.size() == 1 ? "" : "s", r.frames, o.image_size.width,
      o.image_size.height, a.out.c_str(), static_cast<unsigned long long>(o.seed), o.route_length_m,
      secs);
  for (std::size_t i = 0; i < r.traversals.size(); ++i) {
    const auto& t = r.traversals[i];
    std::size_t off = 0;
    double lo = 1e300, hi = -1e300;
    for (const auto& f : t.frames) {
      if (!f.on_route) {
        ++off;
        continue;
      }
      lo = std::min(lo, f.route_m);
      hi = std::max(hi, f.route_m);
    }
    std::printf("  %-12s %-8s %6zu frames  route %.0f-%.0f m", t.name.c_str(),
                o.traversals[i].preset.c_str(), t.frames.size(), off == t.frames.size() ? 0 : lo,
                off == t.frames.size() ? 0 : hi);
    if (off) std::printf("  (%zu off route)", off);
    std::printf("\n");
  }
  std::printf("manifest: %s\n", r.manifest.c_str());
}

struct MatrixArgs {
  std::string out;
  seqloc::SynthMatrixOptions o;
  std::string speeds = "0.8:1.2", segments = "50:150";
  std::string background = "0.3:0.05", path = "0.8:0.03", neighbours = "0.55:0.05";
};

// "A:B" as two numbers (for ranges and mean:sigma pairs).
std::pair<double, double> pair_of(const std::string& s, const std::string& what) {
  const auto c = s.find(':');
  if (c == std::string::npos) throw seqloc::Error(what + ": '" + s + "' is not A:B");
  return {number(s.substr(0, c), what), number(s.substr(c + 1), what)};
}

std::size_t count_of(double v, const std::string& what) {
  if (!(v >= 0) || v != std::floor(v) || v > 1e9)
    throw seqloc::Error(what + ": " + std::to_string(v) + " is not a whole number >= 0");
  return static_cast<std::size_t>(v);
}

void run_matrix(MatrixArgs a) {
  if (a.out.empty()) throw seqloc::Error("--out is required");
  std::tie(a.o.speed_min, a.o.speed_max) = pair_of(a.speeds, "--speeds");
  const auto seg = pair_of(a.segments, "--segments");
  a.o.segment_min = count_of(seg.first, "--segments");
  a.o.segment_max = count_of(seg.second, "--segments");
  std::tie(a.o.background_mean, a.o.background_sigma) = pair_of(a.background, "--background");
  std::tie(a.o.path_mean, a.o.path_sigma) = pair_of(a.path, "--path");
  std::tie(a.o.neighbour_mean, a.o.neighbour_sigma) = pair_of(a.neighbours, "--neighbours");
  const auto t0 = std::chrono::steady_clock::now();
  const seqloc::SynthMatrix m = seqloc::make_synth_matrix(a.o);
  const seqloc::SynthMatrixFiles f = seqloc::write_synth_matrix(a.out, m, a.o);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::size_t on = 0;
  for (std::size_t q = 0; q < m.rows; ++q) on += m.on_map(q);
  std::printf(
      "wrote %s: %zu x %zu similarities (seed %llu, %zu queries on the map, %zu off; %.1f s)\n",
      f.similarity.c_str(), m.rows, m.cols, static_cast<unsigned long long>(a.o.seed), on,
      m.rows - on, secs);
  for (const auto& g : m.segments) {
    std::printf("  queries %5zu-%5zu  %-10s", g.first_query, g.first_query + g.queries - 1,
                seqloc::to_string(g.kind).c_str());
    if (g.kind == seqloc::SynthMatrixSegmentKind::Path)
      std::printf("  speed %.3f from reference %.1f", g.speed, g.start_position);
    std::printf("\n");
  }
  std::printf("truth: %s  positions: %s  segments: %s  options: %s\n", f.truth.c_str(),
              f.positions.c_str(), f.segments.c_str(), f.manifest.c_str());
}

seqloc::app::RegisterCommand reg("synth", 20, [](CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* sub = app.add_subcommand(
      "synth",
      "Render synthetic drives: a route traversed under several conditions, with "
      "ground truth");
  sub->add_option("--out", args->out, "Output folder OUT");
  sub->add_option("--seed", args->seed, "World and traversal seed")->capture_default_str();
  sub->add_option("--traversals", args->traversals, "Comma-separated traversal specs")
      ->capture_default_str();
  auto* frames = sub->add_option("--frames", args->frames,
                                 "Frames per full traversal (sets the route length)");
  auto* length = sub->add_option("--route-length", args->route_length,
                                 "Route length in metres (default 1500)");
  frames->excludes(length);
  sub->add_option("--size", args->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  sub->add_option("--spacing", args->spacing, "Mean distance between frames, metres (default 1.5)");
  sub->add_option("--set", args->sets, "Override [NAME.]FIELD=VALUE (repeatable)");
  sub->add_option("--detour", args->detours, "NAME@AT:LENGTH[:REJOIN|:end] (repeatable)");
  sub->add_option("--threads", args->threads, "Threads (0: all cores; same files for any count)")
      ->capture_default_str();
  sub->add_flag("--force", args->force, "Replace existing non-empty traversal folders");
  sub->add_flag("--list-presets", args->list, "List presets and overridable fields, then exit");
  sub->footer(kFooter);

  auto margs = std::make_shared<MatrixArgs>();
  auto* mx = sub->add_subcommand(
      "matrix",
      "Write a synthetic similarity matrix (rows = queries) with speed changes and a detour off "
      "the map, its ground truth (matching-set CSV) and its segments");
  mx->add_option("--out", margs->out, "Output folder")->required();
  mx->add_option("--queries", margs->o.queries, "Queries (rows)")->capture_default_str();
  mx->add_option("--references", margs->o.references, "Reference frames (columns)")
      ->capture_default_str();
  mx->add_option("--seed", margs->o.seed, "Seed")->capture_default_str();
  mx->add_option("--speeds", margs->speeds, "Speed range MIN:MAX, reference frames per query")
      ->capture_default_str();
  mx->add_option("--segments", margs->segments, "Queries per speed segment MIN:MAX")
      ->capture_default_str();
  mx->add_option("--start", margs->o.start_reference, "Reference position of the first query")
      ->capture_default_str();
  mx->add_option("--detour-start", margs->o.detour_start, "First query off the map")
      ->capture_default_str();
  mx->add_option("--detour-length", margs->o.detour_length, "Queries off the map (0 = no detour)")
      ->capture_default_str();
  mx->add_option("--resume", margs->o.resume_reference,
                 "Reference position after the detour (negative: where the path left)")
      ->capture_default_str();
  mx->add_option("--background", margs->background, "Background MEAN:SIGMA")->capture_default_str();
  mx->add_option("--path", margs->path, "Path cell MEAN:SIGMA")->capture_default_str();
  mx->add_option("--neighbours", margs->neighbours, "Cells beside the path MEAN:SIGMA")
      ->capture_default_str();
  mx->callback([margs] { run_matrix(*margs); });
  sub->callback([args, mx, frames, length] {
    args->frames_given = frames->count() > 0;
    args->length_given = length->count() > 0;
    if (!mx->parsed()) run(*args);
  });
});

}  // namespace
