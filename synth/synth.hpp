#pragma once
// Synthetic drives: a procedural world, a route through it and several traversals of
// that route under different conditions, rendered as image files with ground truth.
// Everything is a pure function of the seed and the options: the same seed and options
// give byte-identical files on every run (own PRNG and draws, no std:: distributions,
// own blur; PNG bytes depend only on the installed libpng/zlib), for any thread count.
//
// World. The route is an open, smooth 2-D curve parameterised by arc length route_m in
// [0, route_length_m] (x/y in metres, a local frame starting at the origin). A camera
// rides along it at 1.6 m height looking sideways (to the right of travel) at scenery
// that is fixed in the world, so that revisiting a place shows the same view with
// parallax: street furniture (lamps, trees, signs, bushes) at 5.5 m, walls/hedges/
// fences at 9 m, buildings with windows at 16 m, a second row of buildings at 38 m, a
// hill band at 500 m and a sky whose clouds differ per traversal (the sky is not a
// place). Every object and texture (multi-octave value noise) is drawn from a hash of
// the seed and its position along the route, so places are distinctive without being
// trivially so. Detours show an off-route region drawn from a different hash.
//
// Output layout of write_synth_drives(out_dir, ...):
//   OUT/<traversal>/frame_000000.png ...   colour PNG (8-bit BGR), one per frame
//   OUT/<traversal>/poses.csv              header `frame,timestamp,x,y,route_m,on_route`
//       frame: index of frame_NNNNNN.png; timestamp: seconds from the traversal start;
//       x,y: metres in the local frame; route_m: arc length along the route (empty when
//       off route); on_route: 1 or 0 (0 on a detour).
//   OUT/synth.yaml                         seed, image size, route length, and for each
//       traversal its name, preset, frame count, speed settings, detours and condition.
// A traversal is rendered into OUT/.<name>.tmp-XXXXXX and renamed to OUT/<name> only
// after every traversal rendered, so an error (or an exception from the progress
// callback) never leaves a half-written traversal folder. An existing non-empty
// OUT/<name> is an error unless SynthOptions::overwrite.
//
// Pixel measures (shifts, jitter, blur, streak lengths) are given at a reference width
// of 160 pixels and scale with the image width, so a condition looks the same at any
// resolution.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace seqloc {

// Appearance of one traversal. Plain numbers, so that any field can be overridden by
// name (set_synth_field) and recorded in synth.yaml.
struct SynthCondition {
  // Light. The scene colour (linear, 0..1) is multiplied by gain and the per-channel
  // cast, fogged, then mapped v -> v^gamma.
  double gain = 1.0;
  double red_gain = 1.0, green_gain = 1.0, blue_gain = 1.0;
  double gamma = 1.0;
  double night_lights = 0.0;  // 0..1: lit windows and lamps, not scaled by gain
  double cloudiness = 0.3;    // 0..1: clouds in the sky (differ per traversal)
  // Weather.
  double fog_density = 0.0;   // per metre: a point at depth d keeps exp(-d*density)
  double fog_level = 0.75;    // brightness of the fog before gain/cast
  double snow_cover = 0.0;    // 0..1: ground, tree tops, wall tops and hills whitened
  double rain_streaks = 0.0;  // streaks per frame
  double snow_flakes = 0.0;   // flakes per frame
  // Sensor (reference pixels / grey levels 0..255).
  double blur_sigma = 0.0;   // Gaussian blur on top of the lens' own 0.5 px
  double noise_sigma = 0.0;  // additive, roughly Gaussian, per pixel and channel
  // Viewpoint.
  double shift_x_px = 0.0;      // constant yaw as an image shift (+ = scene moves right)
  double shift_y_px = 0.0;      // constant pitch as an image shift (+ = horizon lower)
  double scale = 1.0;           // focal length multiplier (zoom), 0.5..2
  double lateral_m = 0.0;       // camera offset towards the scenery (lane), -3..3 m
  double view_jitter_px = 0.0;  // per-frame random shake, sigma
  // Events.
  double occluder_probability = 0.0;  // per frame: 1-3 rectangles/blobs in front
  double occluder_max_area = 0.25;    // largest occluder, fraction of the image area
  double dark_probability = 0.0;      // per frame: a run of near-black frames starts
  double dark_run_max = 1.0;          // longest such run (frames)
};

// The presets: day, dusk, night, fog, rain, snow, tunnels (day with dark runs) and
// shifted (day from another lane, zoomed and rotated). Throws on an unknown name,
// listing the known ones.
SynthCondition synth_preset(const std::string& name);
std::vector<std::string> synth_preset_names();

// A stretch driven off the route: leaves at at_m, drives length_m through an off-route
// region (frames with on_route = 0 and no route_m), rejoins the route at rejoin_m
// (default: where it left; at least at_m). With end_here the traversal ends off route.
// Detour k of any traversal shows off-route region k.
struct SynthDetour {
  double at_m = 0.0;
  double length_m = 100.0;
  double rejoin_m = std::numeric_limits<double>::quiet_NaN();  // NaN = at_m
  bool end_here = false;  // the traversal ends at the end of the detour
};

struct SynthTraversal {
  std::string name;    // folder name: letters, digits, '_', '-', '.', not starting with '.'
  std::string preset;  // recorded in synth.yaml only
  SynthCondition condition;
  double start_m = 0.0;
  double end_m = -1.0;              // < 0: the end of the route
  double spacing_m = 1.5;           // mean distance between frames
  double spacing_jitter = 0.15;     // relative sigma of the distance between frames
  double stop_probability = 0.004;  // per frame: the vehicle stops
  double stop_frames_max = 15;      // a stop repeats the position 1..this many frames
  double fps = 10.0;                // timestamps: frame index / fps
  std::size_t max_frames = 0;       // 0: no limit
  std::vector<SynthDetour> detours;
};

// A traversal named `name` with the preset's condition and the default speed.
SynthTraversal synth_traversal(const std::string& name, const std::string& preset);

// Parses `[NAME=]PRESET[@START:END]` (e.g. "night", "q=night@400:900", "q=fog@300:");
// NAME defaults to PRESET. Throws naming the spec on a bad one.
SynthTraversal parse_synth_traversal(const std::string& spec);

// Overrides one field by name: any SynthCondition field ("gain", "noise_sigma", ...)
// or a traversal field (start_m, end_m, spacing_m, spacing_jitter, stop_probability,
// stop_frames_max, fps, max_frames). Throws on an unknown field, listing the known ones.
void set_synth_field(SynthTraversal& traversal, const std::string& field, double value);
std::vector<std::string> synth_field_names();

struct SynthOptions {
  std::uint64_t seed = 1;
  cv::Size image_size{160, 120};
  double route_length_m = 1500.0;
  std::vector<SynthTraversal> traversals;
  bool overwrite = false;   // replace existing non-empty traversal folders
  int png_compression = 1;  // 0..9 (zlib level; 1 is about as small as 9 for these)
  int threads = 1;          // rendering/encoding threads, 0 = all cores (same files)
};

// Throws on the first invalid option, naming the traversal and field.
void validate_synth_options(const SynthOptions& options);

// The route: an open smooth curve with bends, drawn from the seed.
class SynthRoute {
 public:
  SynthRoute(std::uint64_t seed, double length_m);
  double length_m() const { return length_m_; }
  cv::Point2d position(double route_m) const;   // clamped to [0, length]
  cv::Point2d direction(double route_m) const;  // unit tangent

 private:
  double length_m_;
  double step_m_;
  std::vector<cv::Point2d> points_;
};

// What one frame shows: a place and the per-frame random events.
struct SynthShot {
  double place_m = 0.0;          // route arc length, or the distance along a detour
  bool off_route = false;        // the off-route region instead of the route's scenery
  int detour_index = 0;          // which off-route stretch (each one is a new place)
  bool dark = false;             // near-black frame (tunnel)
  std::uint64_t frame_seed = 0;  // noise, shake, occluders, precipitation
  std::uint64_t sky_seed = 0;    // clouds (the same for a whole traversal)
};

// Renders one frame (CV_8UC3, BGR) of the world drawn from world_seed. Pure: the same
// arguments give the same pixels.
cv::Mat render_synth_frame(std::uint64_t world_seed, const SynthShot& shot,
                           const SynthCondition& condition, cv::Size size = {160, 120});

struct SynthFrame {
  std::size_t index = 0;
  double timestamp = 0.0;
  double x = 0.0, y = 0.0;
  double route_m = std::numeric_limits<double>::quiet_NaN();  // NaN off route
  bool on_route = true;
  bool stopped = false;  // repeats the previous frame's position
  SynthShot shot;
  std::string path;  // the PNG, once written
};

// The frames of traversal `index` (positions, timestamps, events) without rendering.
std::vector<SynthFrame> plan_synth_traversal(const SynthOptions& options, std::size_t index);

struct SynthTraversalResult {
  std::string name;
  std::string dir;  // OUT/<name>
  std::vector<SynthFrame> frames;
};

struct SynthResult {
  std::string out_dir;
  std::string manifest;  // OUT/synth.yaml
  std::vector<SynthTraversalResult> traversals;
  std::size_t frames = 0;
};

struct SynthProgress {
  std::size_t traversal = 0, traversals = 0;  // index and count
  std::string name;
  std::size_t frame = 0, frames = 0;              // within the traversal, frame done
  std::size_t frames_done = 0, frames_total = 0;  // over all traversals
};
using SynthProgressFn = std::function<void(const SynthProgress&)>;

// Renders and writes every traversal (layout above); the callback runs after each
// frame and may throw to abort (nothing is left behind then).
SynthResult write_synth_drives(const std::string& out_dir, const SynthOptions& options,
                               const SynthProgressFn& progress = {});

// Reads OUT/<traversal>/poses.csv back (frames' path set to the PNGs beside it).
std::vector<SynthFrame> read_synth_poses(const std::string& poses_csv);

// Ground truth: for each query frame, the indices (into `map`) of the map frames within
// radius_m - by route arc length or by x/y distance. Off-route frames match nothing.
enum class SynthMatchBy { RouteM, XY };
std::vector<std::vector<std::size_t>> synth_ground_truth(const std::vector<SynthFrame>& query,
                                                         const std::vector<SynthFrame>& map,
                                                         double radius_m,
                                                         SynthMatchBy by = SynthMatchBy::RouteM);

}  // namespace seqloc
