#include "synth/synth.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "io/error.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace seqloc;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("seqloc_test_synth_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p;
}

std::string slurp(const fs::path& p) { return seqloc::test::slurp(p.string()); }

SynthShot shot_at(double m, std::uint64_t frame_seed = 7) {
  SynthShot s;
  s.place_m = m;
  s.frame_seed = frame_seed;
  s.sky_seed = frame_seed * 31 + 1;
  return s;
}

// Grey 32x24 thumbnail, zero mean and unit norm.
cv::Mat thumb(const cv::Mat& bgr) {
  cv::Mat g, t;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::resize(g, t, {32, 24}, 0, 0, cv::INTER_AREA);
  t.convertTo(t, CV_64F);
  t -= cv::mean(t)[0];
  const double n = cv::norm(t);
  return n > 0 ? t / n : t;
}
double ncc(const cv::Mat& a, const cv::Mat& b) { return thumb(a).dot(thumb(b)); }

double mean_grey(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return cv::mean(g)[0];
}

double gradient_energy(const cv::Mat& bgr) {
  cv::Mat g, dx, dy;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::Sobel(g, dx, CV_64F, 1, 0);
  cv::Sobel(g, dy, CV_64F, 0, 1);
  return cv::mean(dx.mul(dx) + dy.mul(dy))[0];
}

SynthCondition clean() {
  SynthCondition c;  // defaults: no noise, no jitter, no events
  return c;
}

SynthOptions small_options(std::size_t frames_each = 30) {
  SynthOptions o;
  o.seed = 11;
  o.route_length_m = 200;
  for (const char* p : {"day", "night"}) {
    auto t = synth_traversal(p, p);
    t.max_frames = frames_each;
    o.traversals.push_back(t);
  }
  return o;
}

}  // namespace

TEST(synth, RenderIsDeterministicAndSeedDependent) {
  const auto cond = synth_preset("rain");  // noise, streaks, occluders, jitter: all random
  const cv::Mat a = render_synth_frame(5, shot_at(123.0), cond);
  const cv::Mat b = render_synth_frame(5, shot_at(123.0), cond);
  ASSERT_EQ(a.type(), CV_8UC3);
  ASSERT_EQ(a.size(), cv::Size(160, 120));
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  const cv::Mat c = render_synth_frame(6, shot_at(123.0), cond);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / a.total(), 5.0);
  const cv::Mat big = render_synth_frame(5, shot_at(123.0), cond, {320, 240});
  EXPECT_EQ(big.size(), cv::Size(320, 240));
}

TEST(synth, WrittenDrivesAreByteIdenticalForOneSeed) {
  auto o = small_options(12);
  o.traversals[1].detours.push_back({});
  o.traversals[1].detours.back().at_m = 5;
  o.traversals[1].detours.back().length_m = 6;
  const fs::path d1 = scratch("det1"), d2 = scratch("det2"), d3 = scratch("det3");
  write_synth_drives(d1.string(), o);
  o.threads = 3;  // the thread count changes nothing
  write_synth_drives(d2.string(), o);
  o.threads = 1;
  for (const char* t : {"day", "night"}) {
    for (int i = 0; i < 12; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%06d.png", i);
      const std::string a = slurp(d1 / t / name);
      ASSERT_FALSE(a.empty()) << t << "/" << name;
      EXPECT_EQ(a, slurp(d2 / t / name)) << t << "/" << name;
    }
    EXPECT_EQ(slurp(d1 / t / "poses.csv"), slurp(d2 / t / "poses.csv"));
  }
  EXPECT_EQ(slurp(d1 / "synth.yaml"), slurp(d2 / "synth.yaml"));
  o.seed = 12;
  write_synth_drives(d3.string(), o);
  EXPECT_NE(slurp(d1 / "day" / "frame_000003.png"), slurp(d3 / "day" / "frame_000003.png"));
  fs::remove_all(d1);
  fs::remove_all(d2);
  fs::remove_all(d3);
}

TEST(synth, PlacesAreDistinctive) {
  // The same place seen in two "day" traversals (different noise, shake, clouds) is far
  // more similar than places 50 m apart, at almost every place along the route.
  const auto day = synth_preset("day");
  int wins = 0, n = 0;
  double same_sum = 0, far_sum = 0;
  for (double m = 20; m < 1400; m += 70) {
    const cv::Mat a = render_synth_frame(3, shot_at(m, 100), day);
    const cv::Mat b = render_synth_frame(3, shot_at(m + 0.3, 200), day);
    const cv::Mat far = render_synth_frame(3, shot_at(m + 50, 200), day);
    const double same = ncc(a, b), other = ncc(a, far);
    same_sum += same;
    far_sum += other;
    wins += same > other + 0.1 ? 1 : 0;
    ++n;
  }
  EXPECT_GT(same_sum / n, 0.85);
  EXPECT_LT(far_sum / n, 0.4);
  EXPECT_GE(wins, n - 1) << wins << " of " << n;
}

TEST(synth, PlacesSurviveConditionChanges) {
  // Not trivially so: under dusk or fog the same place still correlates better than
  // another place does, most of the time.
  for (const char* p : {"dusk", "fog", "snow"}) {
    const auto day = synth_preset("day"), other = synth_preset(p);
    int wins = 0, n = 0;
    for (double m = 30; m < 1400; m += 90) {
      const cv::Mat a = render_synth_frame(3, shot_at(m, 1), day);
      const double same = ncc(a, render_synth_frame(3, shot_at(m, 2), other));
      const double far = ncc(a, render_synth_frame(3, shot_at(m + 50, 2), other));
      wins += same > far ? 1 : 0;
      ++n;
    }
    EXPECT_GE(wins, n * 3 / 4) << p << ": " << wins << " of " << n;
  }
}

TEST(synth, ConditionsDoWhatTheySay) {
  const SynthShot s = shot_at(400);
  const cv::Mat base = render_synth_frame(2, s, clean());

  SynthCondition dim = clean();
  dim.gain = 0.4;
  EXPECT_LT(mean_grey(render_synth_frame(2, s, dim)), 0.6 * mean_grey(base));

  SynthCondition red = clean();
  red.red_gain = 1.4;
  red.blue_gain = 0.6;
  const cv::Scalar m0 = cv::mean(base), m1 = cv::mean(render_synth_frame(2, s, red));
  EXPECT_GT(m1[2], m0[2] * 1.15);  // BGR: red up
  EXPECT_LT(m1[0], m0[0] * 0.8);   // blue down

  SynthCondition gamma = clean();
  gamma.gamma = 1.8;
  EXPECT_LT(mean_grey(render_synth_frame(2, s, gamma)), 0.85 * mean_grey(base));

  SynthCondition blur = clean();
  blur.blur_sigma = 2.5;
  EXPECT_LT(gradient_energy(render_synth_frame(2, s, blur)), 0.4 * gradient_energy(base));

  SynthCondition noise = clean();
  noise.noise_sigma = 10;
  const cv::Mat noisy = render_synth_frame(2, s, noise);
  cv::Mat diff;
  cv::subtract(noisy, base, diff, cv::noArray(), CV_32F);
  cv::Scalar mean_d, std_d;
  cv::meanStdDev(diff.reshape(1), mean_d, std_d);
  EXPECT_NEAR(std_d[0], 10.0, 2.0);
  EXPECT_NEAR(mean_d[0], 0.0, 1.0);
  EXPECT_GT(gradient_energy(noisy), gradient_energy(base) + 300);

  SynthCondition fog = clean();
  fog.fog_density = 0.08;
  cv::Scalar mean_b, std_b, mean_f, std_f;
  const cv::Range upper(0, 60);  // sky and buildings: far enough to fade
  cv::meanStdDev(base.rowRange(upper), mean_b, std_b);
  cv::meanStdDev(render_synth_frame(2, s, fog).rowRange(upper), mean_f, std_f);
  EXPECT_LT(std_f[1], 0.5 * std_b[1]);

  SynthShot dark = s;
  dark.dark = true;
  EXPECT_LT(mean_grey(render_synth_frame(2, dark, synth_preset("day"))), 8.0);

  SynthCondition occ = clean();
  occ.occluder_probability = 1.0;
  occ.occluder_max_area = 0.4;
  EXPECT_GT(cv::norm(render_synth_frame(2, s, occ), base, cv::NORM_L1) / base.total(), 3.0);

  SynthCondition shifted = clean();
  shifted.shift_x_px = 10;
  const cv::Mat sh = render_synth_frame(2, s, shifted);
  // A 10 px shift to the right: the shifted frame's columns 20..149 match the base's 10..139.
  const double aligned = cv::norm(sh.colRange(20, 150), base.colRange(10, 140), cv::NORM_L1);
  const double unaligned = cv::norm(sh.colRange(20, 150), base.colRange(20, 150), cv::NORM_L1);
  EXPECT_LT(aligned, 0.5 * unaligned);

  // Night: much darker, but lit windows/lamps somewhere.
  const cv::Mat night = render_synth_frame(2, s, synth_preset("night"));
  EXPECT_LT(mean_grey(night), 0.35 * mean_grey(base));
}

TEST(synth, PlanIsMonotoneExceptStops) {
  SynthOptions o;
  o.seed = 4;
  o.route_length_m = 600;
  auto t = synth_traversal("q", "tunnels");
  t.start_m = 100;
  t.end_m = 500;
  t.stop_probability = 0.05;
  o.traversals.push_back(t);
  const auto frames = plan_synth_traversal(o, 0);
  ASSERT_GT(frames.size(), 200u);
  std::size_t stops = 0, dark = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    EXPECT_EQ(f.index, i);
    ASSERT_TRUE(f.on_route);
    EXPECT_GE(f.route_m, 100.0);
    EXPECT_LE(f.route_m, 500.0);
    dark += f.shot.dark ? 1 : 0;
    if (i == 0) continue;
    EXPECT_GT(f.timestamp, frames[i - 1].timestamp);
    if (f.stopped) {
      ++stops;
      EXPECT_EQ(f.route_m, frames[i - 1].route_m);
      EXPECT_EQ(f.x, frames[i - 1].x);
    } else {
      EXPECT_GT(f.route_m, frames[i - 1].route_m);
      const double step = f.route_m - frames[i - 1].route_m;
      EXPECT_NEAR(std::hypot(f.x - frames[i - 1].x, f.y - frames[i - 1].y), step,
                  0.01 + 0.01 * step);
    }
  }
  EXPECT_GT(stops, 0u);
  EXPECT_GT(dark, 0u);
  EXPECT_LT(frames.front().route_m, 102.0);
  EXPECT_GT(frames.back().route_m, 494.0);
}

TEST(synth, DetoursLeaveTheRoute) {
  SynthOptions o;
  o.seed = 9;
  o.route_length_m = 400;
  auto t = synth_traversal("q", "day");
  t.stop_probability = 0;
  SynthDetour d;
  d.at_m = 100;
  d.length_m = 60;
  d.rejoin_m = 150;
  t.detours.push_back(d);
  SynthDetour e;
  e.at_m = 300;
  e.length_m = 40;
  e.end_here = true;
  t.detours.push_back(e);
  o.traversals.push_back(t);
  const auto frames = plan_synth_traversal(o, 0);
  std::size_t off = 0;
  double last_route = -1;
  for (const auto& f : frames) {
    if (!f.on_route) {
      ++off;
      EXPECT_TRUE(std::isnan(f.route_m));
      EXPECT_TRUE(f.shot.off_route);
      continue;
    }
    EXPECT_GT(f.route_m, last_route);
    EXPECT_FALSE(f.route_m > 101 && f.route_m < 149) << f.route_m;
    last_route = f.route_m;
  }
  EXPECT_GT(off, 50u);
  EXPECT_FALSE(frames.back().on_route);  // ended on the second detour
  EXPECT_LT(last_route, 301);
  // Off-route scenery is a new place.
  const auto day = synth_preset("day");
  const cv::Mat on = render_synth_frame(1, shot_at(120), day);
  SynthShot away = shot_at(120);
  away.off_route = true;
  EXPECT_LT(ncc(on, render_synth_frame(1, away, day)), 0.6);
}

TEST(synth, WritesLayoutAndPoses) {
  const fs::path out = scratch("layout");
  auto o = small_options(25);
  std::size_t calls = 0;
  const auto r = write_synth_drives(out.string(), o, [&](const SynthProgress& p) {
    ++calls;
    EXPECT_EQ(p.frames_total, 50u);
    EXPECT_EQ(p.frames_done, calls);
  });
  EXPECT_EQ(calls, 50u);
  EXPECT_EQ(r.frames, 50u);
  ASSERT_EQ(r.traversals.size(), 2u);
  EXPECT_TRUE(fs::is_regular_file(out / "synth.yaml"));
  const std::string yaml = slurp(out / "synth.yaml");
  EXPECT_NE(yaml.find("seed: 11"), std::string::npos);
  EXPECT_NE(yaml.find("noise_sigma: 7"), std::string::npos);  // night's
  for (const auto& t : r.traversals) {
    std::size_t pngs = 0;
    for (const auto& e : fs::directory_iterator(t.dir)) pngs += e.path().extension() == ".png";
    EXPECT_EQ(pngs, 25u);
    std::ifstream csv(fs::path(t.dir) / "poses.csv");
    std::string header;
    std::getline(csv, header);
    EXPECT_EQ(header, "frame,timestamp,x,y,route_m,on_route");
    const auto back = read_synth_poses((fs::path(t.dir) / "poses.csv").string());
    ASSERT_EQ(back.size(), 25u);
    for (std::size_t i = 0; i < back.size(); ++i) {
      EXPECT_EQ(back[i].path, t.frames[i].path);
      EXPECT_NEAR(back[i].route_m, t.frames[i].route_m, 1e-3);
      EXPECT_NEAR(back[i].x, t.frames[i].x, 1e-3);
    }
    const cv::Mat img = cv::imread(t.frames[3].path, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(img.size(), cv::Size(160, 120));
    EXPECT_EQ(img.type(), CV_8UC3);
  }
  // No temporary folders left behind.
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();

  // A second write refuses the non-empty folders, unless told to overwrite.
  EXPECT_THROW(write_synth_drives(out.string(), o), Error);
  o.overwrite = true;
  o.traversals[0].max_frames = 5;
  write_synth_drives(out.string(), o);
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(out / "day")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, 5u);
  fs::remove_all(out);
}

TEST(synth, AnErrorMidwayLeavesNoTraversalFolder) {
  const fs::path out = scratch("atomic");
  const auto o = small_options(20);
  auto fail = [](const SynthProgress& p) {
    if (p.traversal == 1 && p.frame == 10) throw Error("injected failure");
  };
  EXPECT_THROW(write_synth_drives(out.string(), o, fail), Error);
  ASSERT_TRUE(fs::is_directory(out));
  EXPECT_TRUE(fs::is_empty(out));
  // A traversal name that cannot be a folder fails before anything is written.
  auto bad = o;
  bad.traversals[1].name = "../x";
  EXPECT_THROW(write_synth_drives(out.string(), bad), Error);
  EXPECT_TRUE(fs::is_empty(out));
  fs::remove_all(out);
}

TEST(synth, ThreeHundredFramesAreQuick) {
  const fs::path out = scratch("speed");
  SynthOptions o;
  o.route_length_m = 500;
  auto t = synth_traversal("night", "night");
  t.max_frames = 300;
  o.traversals.push_back(t);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = write_synth_drives(out.string(), o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.frames, 300u);
  std::printf("300 frames of 160x120 written in %.2f s\n", s);
  EXPECT_LT(s, 60.0);  // about 1 s in Release on one core; generous for loaded machines
  fs::remove_all(out);
}

TEST(synth, GroundTruthByRouteAndXY) {
  SynthOptions o;
  o.seed = 2;
  o.route_length_m = 300;
  o.traversals = {synth_traversal("a", "day"), synth_traversal("b", "night")};
  o.traversals[1].start_m = 100;
  o.traversals[1].spacing_m = 2.3;
  SynthDetour d;
  d.at_m = 150;
  d.length_m = 20;
  o.traversals[1].detours.push_back(d);
  const auto a = plan_synth_traversal(o, 0), b = plan_synth_traversal(o, 1);
  const auto gt = synth_ground_truth(b, a, 5.0);
  const auto gxy = synth_ground_truth(b, a, 5.0, SynthMatchBy::XY);
  ASSERT_EQ(gt.size(), b.size());
  for (std::size_t q = 0; q < b.size(); ++q) {
    if (!b[q].on_route) {
      EXPECT_TRUE(gt[q].empty());
      EXPECT_TRUE(gxy[q].empty());
      continue;
    }
    EXPECT_FALSE(gt[q].empty());
    for (std::size_t m = 0; m < a.size(); ++m) {
      const bool in = std::abs(a[m].route_m - b[q].route_m) <= 5.0;
      EXPECT_EQ(std::binary_search(gt[q].begin(), gt[q].end(), m), in);
    }
    // XY distance never exceeds arc length, so every route match within 5 m by arc
    // length is also one by x/y; x/y may add a few on bends.
    for (auto m : gt[q]) EXPECT_TRUE(std::binary_search(gxy[q].begin(), gxy[q].end(), m));
  }
}

TEST(synth, BadOptionsAreClearErrors) {
  try {
    synth_preset("dawn");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dawn"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("night"), std::string::npos);
  }
  EXPECT_THROW(parse_synth_traversal("q=dawn"), Error);
  EXPECT_THROW(parse_synth_traversal("q=day@12"), Error);
  EXPECT_THROW(parse_synth_traversal("q=day@a:b"), Error);
  const auto t = parse_synth_traversal("q=night@300:");
  EXPECT_EQ(t.name, "q");
  EXPECT_EQ(t.preset, "night");
  EXPECT_EQ(t.start_m, 300);
  EXPECT_LT(t.end_m, 0);
  EXPECT_EQ(parse_synth_traversal("fog").name, "fog");

  auto tr = synth_traversal("x", "day");
  set_synth_field(tr, "gain", 0.25);
  EXPECT_EQ(tr.condition.gain, 0.25);
  set_synth_field(tr, "max_frames", 10);
  EXPECT_EQ(tr.max_frames, 10u);
  try {
    set_synth_field(tr, "gian", 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gain"), std::string::npos);
  }

  SynthOptions o;
  o.traversals = {synth_traversal("x", "day")};
  o.traversals[0].condition.gamma = -1;
  try {
    validate_synth_options(o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gamma"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'x'"), std::string::npos);
  }
  o.traversals[0].condition.gamma = 1;
  o.traversals[0].end_m = 5000;
  EXPECT_THROW(validate_synth_options(o), Error);
  o.traversals[0].end_m = -1;
  o.traversals.push_back(o.traversals[0]);
  EXPECT_THROW(validate_synth_options(o), Error);  // duplicate name
  o.traversals.pop_back();
  o.image_size = {4, 4};
  EXPECT_THROW(validate_synth_options(o), Error);
}

TEST(synth, CommandLine) {
  const std::string bin = SEQLOC_BINARY;
  if (!fs::exists(bin)) GTEST_SKIP() << "no seqloc binary at " << bin;
  const fs::path out = scratch("cli");
  const fs::path log = scratch("cli.log");
  auto run = [&](const std::string& args) {
    const int rc = std::system((bin + " synth " + args + " > " + log.string() + " 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  ASSERT_EQ(run("--help"), 0);
  EXPECT_NE(slurp(log).find("poses.csv"), std::string::npos);
  EXPECT_EQ(run("--out " + out.string() + " --size 160by120"), 1);
  EXPECT_NE(slurp(log).find("160by120"), std::string::npos);
  EXPECT_EQ(run("--out " + out.string() + " --traversals day,dawn"), 1);
  EXPECT_NE(slurp(log).find("dawn"), std::string::npos);
  ASSERT_EQ(run("--out " + out.string() +
                " --frames 15 --traversals map=day,q=night@5: --set q.noise_sigma=3"
                " --detour q@10:6"),
            0)
      << slurp(log);
  const std::string summary = slurp(log);
  EXPECT_NE(summary.find("q"), std::string::npos);
  EXPECT_EQ(summary.find("synth: "), std::string::npos);  // no progress line in a pipe
  EXPECT_TRUE(fs::is_regular_file(out / "map" / "frame_000014.png"));
  EXPECT_FALSE(fs::exists(out / "map" / "frame_000015.png"));
  EXPECT_NE(slurp(out / "q" / "poses.csv").find(",,0\n"), std::string::npos);
  EXPECT_EQ(run("--out " + out.string() + " --frames 15 --traversals map=day"), 1);
  EXPECT_EQ(run("--out " + out.string() + " --frames 15 --traversals map=day --force"), 0);
  fs::remove_all(out);
  fs::remove(log);
}
