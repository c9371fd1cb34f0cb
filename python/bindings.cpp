// The Python module seqloc._seqloc (pybind11): the public C++ API (include/seqloc/*.hpp)
// and the evaluation harness. python/seqloc/__init__.py re-exports it with the Python
// conveniences; __init__.pyi holds the type stubs. Errors are seqloc.Error (a RuntimeError)
// with the message the command line prints after "error: ".
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <tuple>
#include <cstring>

#include "api/convert.hpp"
#include "engine/query_stream.hpp"
#include "eval/eval_methods.hpp"
#include "runs/results.hpp"
#include "seqloc/seqloc.hpp"

namespace py = pybind11;
namespace api = seqloc::api;

namespace {

// Keeps a NumPy array alive for as long as a map wraps its rows (released under the GIL).
std::shared_ptr<const void> keep_alive(const py::array& a) {
  auto* ref = new py::object(a);
  return std::shared_ptr<const void>(a.data(), [ref](const void*) {
    py::gil_scoped_acquire gil;
    delete ref;
  });
}

// A 2-D array of rows as descriptors: uint8 packed codes (bits = 8 * columns unless given)
// or float32 vectors; C-contiguous arrays are wrapped, not copied.
api::DescriptorArray descriptor_rows(const py::array& a, std::size_t bits, const std::string& what) {
  if (a.ndim() != 2)
    throw seqloc::Error(what + ": expected a 2-D array (one descriptor a row), got " +
                        std::to_string(a.ndim()) + "-D");
  py::array c = a;
  if (!(a.flags() & py::array::c_style)) c = py::array::ensure(a, py::array::c_style);
  api::DescriptorArray d;
  d.rows = static_cast<std::size_t>(c.shape(0));
  if (py::isinstance<py::array_t<std::uint8_t>>(c)) {
    const std::size_t bytes = static_cast<std::size_t>(c.shape(1));
    if (bytes % 8 != 0)
      throw seqloc::Error(what + ": binary codes need 8 * ceil(bits / 64) bytes a row, got " +
                          std::to_string(bytes) + " (pad the rows with zero bytes)");
    d.kind = api::DescriptorKind::Binary;
    d.dims = bits ? bits : bytes * 8;
    if (d.dims > bytes * 8 || (d.dims + 63) / 64 * 8 != bytes)
      throw seqloc::Error(what + ": " + std::to_string(bits) + " bits do not fit rows of " +
                          std::to_string(bytes) + " bytes");
  } else if (py::isinstance<py::array_t<float>>(c)) {
    d.kind = api::DescriptorKind::Float;
    d.dims = static_cast<std::size_t>(c.shape(1));
  } else {
    throw seqloc::Error(what + ": expected uint8 rows (binary codes) or float32 rows, got " +
                        std::string(py::str(c.dtype())) + " (use a.astype(numpy.float32))");
  }
  d.data = c.data();
  d.owner = keep_alive(c);
  return d;
}

struct PyAnswer {
  api::Answer a;
};

api::Answer localize_array(api::Localizer& loc, const py::array& x) {
  if (py::isinstance<py::array_t<std::uint8_t>>(x)) {
    if (x.ndim() == 1) {
      if (!(x.flags() & py::array::c_style))
        throw seqloc::Error("localizer: the query code must be contiguous");
      return loc.localize_code(
          api::Span<std::uint8_t>(static_cast<const std::uint8_t*>(x.data()), x.shape(0)));
    }
    if (x.ndim() == 2 || x.ndim() == 3) {
      api::ImageView v;
      v.data = static_cast<const std::uint8_t*>(x.data());
      v.height = static_cast<int>(x.shape(0));
      v.width = static_cast<int>(x.shape(1));
      v.channels = x.ndim() == 3 ? static_cast<int>(x.shape(2)) : 1;
      if (x.strides(x.ndim() - 1) != 1 || (x.ndim() == 3 && x.strides(1) != v.channels))
        throw seqloc::Error("localizer: the image's pixels must be contiguous within a row");
      v.stride = static_cast<std::size_t>(x.strides(0));
      py::gil_scoped_release nogil;
      return loc.localize(v);
    }
    throw seqloc::Error("localizer: a uint8 query must be 1-D (a packed code) or 2-D / 3-D (an image)");
  }
  if (py::isinstance<py::array_t<float>>(x)) {
    if (x.ndim() != 1 || !(x.flags() & py::array::c_style))
      throw seqloc::Error("localizer: a float32 query must be one contiguous 1-D vector");
    return loc.localize(api::Span<float>(static_cast<const float*>(x.data()), x.shape(0)));
  }
  throw seqloc::Error("localizer: expected a uint8 code, a float32 vector or a uint8 image, got " +
                      std::string(py::str(x.dtype())));
}

py::list answer_list(const std::vector<api::Answer>& v) {
  py::list out;
  for (const auto& a : v) out.append(PyAnswer{a});
  return out;
}

}  // namespace

PYBIND11_MODULE(_seqloc, m) {
  m.doc() = "seqloc: life-long visual place recognition on multi-sequence maps (C++ engine).";
  static py::exception<seqloc::Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const seqloc::Error& e) {
      error(e.what());
    }
  });
  m.attr("__version__") = SEQLOC_VERSION_STRING;

  py::class_<api::DescriptorSettings>(m, "DescriptorSettings",
                                      "The config's descriptor: section (how images are described).")
      .def(py::init<>())
      .def_readwrite("method", &api::DescriptorSettings::method, "'ldb' or 'thumbnail'")
      .def_readwrite("channels", &api::DescriptorSettings::channels, "e.g. ['grey'], ['ii:0.48']")
      .def_readwrite("ldb_bits", &api::DescriptorSettings::ldb_bits,
                     "'even256', 'full', or an LDB selection file")
      .def_readwrite("ldb_selection_bits", &api::DescriptorSettings::ldb_selection_bits)
      .def_readwrite("thumbnail_width", &api::DescriptorSettings::thumbnail_width)
      .def_readwrite("thumbnail_height", &api::DescriptorSettings::thumbnail_height)
      .def_readwrite("thumbnail_patch", &api::DescriptorSettings::thumbnail_patch)
      .def_readwrite("thumbnail_unit_norm", &api::DescriptorSettings::thumbnail_unit_norm)
      .def_readwrite("group", &api::DescriptorSettings::group);

  py::class_<api::SearchSettings> s(m, "SearchSettings",
                                    "The config's localizer: section (the graph search); every "
                                    "key of configs/default.yaml is an attribute.");
  s.def(py::init<>());
#define FIELD(f) s.def_readwrite(#f, &api::SearchSettings::f)
  FIELD(non_match_cost); FIELD(speeds); FIELD(speed_change_cost); FIELD(speed_entry_cost);
  FIELD(step_min); FIELD(step_max); FIELD(transition_penalty); FIELD(sigma); FIELD(normalisation);
  FIELD(normalisation_window); FIELD(contrast_floor); FIELD(contrast_leave_one_out); FIELD(standout_entry);
  FIELD(background_frames);
  FIELD(distinct_radius); FIELD(margin_window); FIELD(off_map_margin); FIELD(confidence_center);
  FIELD(confidence_slope); FIELD(decay); FIELD(expansion_rate); FIELD(max_nodes);
  FIELD(hypothesis_radius); FIELD(switch_cost); FIELD(lost_window); FIELD(lost_fraction);
  FIELD(relocalization_candidates); FIELD(relocalization_cost); FIELD(relocalization_interval); FIELD(relocalization_confidence);
  FIELD(relocalization_trace); FIELD(max_lag);
#undef FIELD

  py::class_<api::Config>(m, "Config",
                          "The Localizer's settings (the YAML config as a plain object). "
                          "Config() holds the engine defaults; load_config(path) reads a file.")
      .def(py::init<>())
      .def_readwrite("descriptor", &api::Config::descriptor)
      .def_readwrite("search", &api::Config::search)
      .def_readwrite("float_metric", &api::Config::float_metric, "'l2', 'cosine' or 'l1'")
      .def_readwrite("candidate_index", &api::Config::candidate_index,
                     "'exact', 'lsh:tables=8,key=20', 'kdtree', ...")
      .def_readwrite("correspondence_radius_m", &api::Config::correspondence_radius_m)
      .def("check", &api::check_config, "Raise seqloc.Error naming the first bad field.");
  m.def("load_config", &api::load_config, py::arg("path"),
        "Read a YAML config (the command line's --config) into a Config.");

  py::class_<api::DriveInput>(m, "Drive", "A recorded drive on disk for Map.build.")
      .def(py::init([](std::string name, std::string path, std::string condition,
                       std::string poses, std::size_t video_step) {
             return api::DriveInput{std::move(name), std::move(path), std::move(condition),
                                    std::move(poses), video_step};
           }),
           py::arg("name"), py::arg("path"), py::arg("condition") = "", py::arg("poses") = "",
           py::arg("video_step") = 1)
      .def_readwrite("name", &api::DriveInput::name)
      .def_readwrite("path", &api::DriveInput::path)
      .def_readwrite("condition", &api::DriveInput::condition)
      .def_readwrite("poses", &api::DriveInput::poses)
      .def_readwrite("video_step", &api::DriveInput::video_step);

  py::class_<api::Map>(m, "Map",
                       "A multi-sequence map. Map.load(dir), Map.build(config, drives), "
                       "Map.from_arrays(...); map.save(dir).")
      .def_static("load", &api::Map::load, py::arg("path"), py::arg("verify_checksums") = true,
                  py::call_guard<py::gil_scoped_release>(),
                  "Load a map folder (as written by build-map or save).")
      .def_static(
          "build",
          [](const api::Config& c, const std::vector<api::DriveInput>& drives,
             const std::string& correspondences, bool skip_unreadable) {
            api::BuildSettings b{correspondences, skip_unreadable};
            return api::Map::build(c, drives, b);
          },
          py::arg("config"), py::arg("drives"), py::arg("correspondences") = "positions",
          py::arg("skip_unreadable") = false, py::call_guard<py::gil_scoped_release>(),
          "Describe the drives' images (folders, lists, videos; .npy drives: an external map) "
          "with config.descriptor on every core.")
      .def_static(
          "_from_arrays",
          [](const std::vector<std::tuple<std::string, std::string, py::array, py::object>>& seqs,
             std::size_t bits, const std::string& correspondences, double radius) {
            std::vector<api::SequenceInput> in;
            for (const auto& [name, condition, rows, positions] : seqs) {
              api::SequenceInput s;
              s.name = name;
              s.condition = condition;
              s.descriptors = descriptor_rows(rows, bits, "sequence '" + name + "'");
              if (!positions.is_none()) {
                auto p = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(positions);
                if (!p || p.ndim() != 2 || p.shape(1) != 2)
                  throw seqloc::Error("sequence '" + name + "': positions must be an N x 2 array of x, y metres");
                for (py::ssize_t i = 0; i < p.shape(0); ++i) s.positions.push_back({p.at(i, 0), p.at(i, 1)});
              }
              in.push_back(std::move(s));
            }
            return api::Map::from_descriptors(in, api::BuildSettings{correspondences, false}, radius);
          },
          py::arg("sequences"), py::arg("bits") = 0, py::arg("correspondences") = "positions",
          py::arg("radius") = 25.0)
      .def("save", &api::Map::save, py::arg("path"), py::arg("replace") = false,
           py::call_guard<py::gil_scoped_release>(),
           "Save atomically (a temporary folder swapped in); replace=True over an existing map.")
      .def_property_readonly("sequence_names",
                             [](const api::Map& m) {
                               std::vector<std::string> n;
                               for (std::size_t i = 0; i < m.sequence_count(); ++i)
                                 n.push_back(m.sequence_name(i));
                               return n;
                             })
      .def_property_readonly("sequence_sizes",
                             [](const api::Map& m) {
                               std::vector<std::size_t> n;
                               for (std::size_t i = 0; i < m.sequence_count(); ++i)
                                 n.push_back(m.sequence_size(i));
                               return n;
                             })
      .def_property_readonly("frame_count", &api::Map::frame_count)
      .def_property_readonly("correspondence_count", &api::Map::correspondence_count)
      .def_property_readonly("descriptor_kind",
                             [](const api::Map& m) {
                               return m.descriptor_kind() == api::DescriptorKind::Binary ? "binary" : "float";
                             })
      .def_property_readonly("descriptor_dims", &api::Map::descriptor_dims)
      .def_property_readonly("descriptor_summary", &api::Map::descriptor_summary)
      .def_property_readonly("external_descriptors", &api::Map::external_descriptors)
      .def("__len__", &api::Map::frame_count)
      .def(
          "descriptors",
          [](py::object self, std::size_t t) {
            const api::Map& m = self.cast<const api::Map&>();
            const api::DescriptorArray d = m.descriptors(t);
            py::array out;
            if (d.kind == api::DescriptorKind::Binary)
              out = py::array_t<std::uint8_t>({d.rows, (d.dims + 63) / 64 * 8},
                                              static_cast<const std::uint8_t*>(d.data), self);
            else
              out = py::array_t<float>({d.rows, d.dims}, static_cast<const float*>(d.data), self);
            py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
            return out;
          },
          py::arg("sequence"), "The descriptors of a sequence: a read-only view (no copy).")
      .def(
          "position",
          [](const api::Map& m, std::size_t t, std::size_t j) -> py::object {
            const auto p = m.position(t, j);
            if (!p) return py::none();
            return py::make_tuple(p->x, p->y);
          },
          py::arg("sequence"), py::arg("frame"), "(x, y) metres where the frame was taken, or None.")
      .def("__repr__", [](const api::Map& m) {
        return "<seqloc.Map " + std::to_string(m.sequence_count()) + " sequences, " +
               std::to_string(m.frame_count()) + " frames, " + m.descriptor_summary() + ">";
      });

  py::class_<PyAnswer>(m, "Answer", "What the Localizer says about one query (a results CSV row).")
      .def_property_readonly("query", [](const PyAnswer& a) { return a.a.query; })
      .def_property_readonly("state", [](const PyAnswer& a) { return a.a.matched() ? "real" : "hidden"; },
                             "'real' (a match) or 'hidden' (no match), as in the results CSV")
      .def_property_readonly("matched", [](const PyAnswer& a) { return a.a.matched(); })
      .def_property_readonly("sequence", [](const PyAnswer& a) -> py::object {
        if (!a.a.matched()) return py::none();
        return py::str(a.a.sequence);
      })
      .def_property_readonly("frame", [](const PyAnswer& a) -> py::object {
        if (!a.a.matched()) return py::none();
        return py::int_(a.a.frame);
      })
      .def_property_readonly("cost", [](const PyAnswer& a) { return a.a.cost; })
      .def_property_readonly("confidence", [](const PyAnswer& a) -> py::object {
        if (!a.a.confidence) return py::none();
        return py::float_(*a.a.confidence);
      })
      .def_property_readonly("position", [](const PyAnswer& a) -> py::object {
        if (!a.a.position) return py::none();
        return py::make_tuple(a.a.position->x, a.a.position->y);
      })
      .def_property_readonly("lost", [](const PyAnswer& a) { return a.a.lost; })
      .def_property_readonly("relocalized", [](const PyAnswer& a) { return a.a.relocalized; })
      .def_property_readonly("evaluations", [](const PyAnswer& a) { return a.a.evaluations; })
      .def("__repr__", [](const PyAnswer& a) {
        return "<seqloc.Answer query " + std::to_string(a.a.query) +
               (a.a.matched() ? ": " + a.a.sequence + " frame " + std::to_string(a.a.frame)
                              : std::string(": no match")) +
               ", cost " + std::to_string(a.a.cost) + ">";
      });

  py::class_<api::Localizer>(m, "Localizer",
                             "Localizer(map, config=Config()): one query at a time, an Answer back.")
      .def(py::init([](const api::Map& map, const api::Config* c) {
             return api::Localizer(map, c ? *c : api::Config{});
           }),
           py::arg("map"), py::arg("config") = nullptr)
      .def(
          "localize",
          [](api::Localizer& l, py::object x) {
            // Arrays first: the per-call path of a stream of descriptors (a failed hasattr
            // lookup on an array costs about half a microsecond).
            if (py::isinstance<py::array>(x))
              return PyAnswer{localize_array(l, py::reinterpret_borrow<py::array>(x))};
            if (py::isinstance<py::str>(x) || py::hasattr(x, "__fspath__")) {
              const std::string path = py::str(py::module_::import("os").attr("fspath")(x));
              py::gil_scoped_release nogil;
              return PyAnswer{l.localize_file(path)};
            }
            throw seqloc::Error("localizer: expected a numpy array (code, vector or image) or an image path");
          },
          py::arg("query"),
          "One query: a uint8 1-D packed code, a float32 1-D vector, a uint8 H x W (grey) or "
          "H x W x 3 (BGR) image, or an image path (read as `seqloc localize` reads it).")
      .def(
          "localize_code",
          [](api::Localizer& l, py::array_t<std::uint8_t, py::array::c_style> code) {
            return PyAnswer{l.localize_code(api::Span<std::uint8_t>(code.data(), code.size()))};
          },
          py::arg("code"), "One packed binary code (uint8, 8 * ceil(bits / 64) bytes).")
      .def(
          "localize_file",
          [](api::Localizer& l, const std::string& path) { return PyAnswer{l.localize_file(path)}; },
          py::arg("path"), py::call_guard<py::gil_scoped_release>(), "One image file.")
      .def("take_final_path", [](api::Localizer& l) { return answer_list(l.take_final_path()); },
           "Final-path answers that can no longer change since the last call (revised answers).")
      .def("finish", [](api::Localizer& l) { return answer_list(l.finish()); },
           "End of the stream: the rest of the final path.")
      .def("reset", &api::Localizer::reset, "Forget the stream; the next query is query 0.")
      .def_property_readonly("queries", &api::Localizer::queries)
      .def_property_readonly("config", &api::Localizer::config)
      .def_property_readonly("map", &api::Localizer::map);

  // The evaluation harness (seqloc eval's methods on descriptors) -> report.json's text.
  m.def(
      "_evaluate",
      [](const api::Map& map, py::object queries, const api::Config& config, const std::string& gt,
         const std::string& gt_sequence, double gt_radius, bool gt_places,
         const std::vector<std::string>& methods, bool sweep, std::size_t sweep_points) {
        const seqloc::LocalizerConfig cfg = api::to_engine(config);
        seqloc::DescriptorMatrix q;
        std::vector<std::string> images;
        std::string query_name;
        if (py::isinstance<py::array>(queries)) {
          const api::DescriptorArray d =
              descriptor_rows(queries, map.descriptor_kind() == api::DescriptorKind::Binary ? map.descriptor_dims() : 0,
                              "queries");
          q = d.kind == api::DescriptorKind::Binary
                  ? seqloc::DescriptorMatrix::wrap_binary(static_cast<const std::uint64_t*>(d.data), d.rows, d.dims, d.owner)
                  : seqloc::DescriptorMatrix::wrap_floats(static_cast<const float*>(d.data), d.rows, d.dims, d.owner);
          query_name = "(array)";
        } else {
          query_name = py::str(queries);
          py::gil_scoped_release nogil;
          q = seqloc::read_query_drive(query_name, cfg.descriptor, &images);
        }
        py::gil_scoped_release nogil;
        const seqloc::Map& em = map.engine_map();
        seqloc::TruthSpec spec;
        spec.source = gt;
        spec.sequence = gt_sequence;
        spec.radius = gt_radius;
        spec.places = gt_places;
        const seqloc::GroundTruth truth = seqloc::load_ground_truth(spec, em, q.rows(), images);
        seqloc::MethodInputs in;  // no FAB-MAP model: its methods refuse, naming it
        in.map = &em;
        in.queries = &q;
        in.config = &cfg;
        in.truth = &truth;
        in.options.sweep = sweep;
        in.options.sweep_points = sweep_points;
        for (const std::string& method : methods) seqloc::eval_method(method);  // before the work
        std::vector<seqloc::MethodReport> reports;
        for (const std::string& method : methods)
          reports.push_back(seqloc::run_eval_method(method, in).report);
        seqloc::EvalContext ctx;
        ctx.query = query_name;
        ctx.truth_rule = truth.rule;
        ctx.descriptor = map.descriptor_summary();
        ctx.config = "(python)";
        ctx.map_sequences = em.sequence_count();
        ctx.map_frames = em.frame_count();
        ctx.queries = q.rows();
        ctx.queries_with_truth = truth.queries_with_match();
        return seqloc::report_json(ctx, reports);
      },
      py::arg("map"), py::arg("queries"), py::arg("config"), py::arg("gt"), py::arg("gt_sequence"),
      py::arg("gt_radius"), py::arg("gt_places"), py::arg("methods"), py::arg("sweep"),
      py::arg("sweep_points"));

  // The registry of the harness's methods: (name, description, needs) in report order.
  m.def("_methods", [] {
    std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> out;
    for (const seqloc::EvalMethod& e : seqloc::eval_methods()) {
      std::vector<std::string> needs;
      if (e.has_need(seqloc::kNeedsDescriptors)) needs.push_back("descriptors");
      if (e.has_need(seqloc::kNeedsImages)) needs.push_back("images");
      if (e.has_need(seqloc::kNeedsFabMapModel)) needs.push_back("fabmap_model");
      if (e.has_need(seqloc::kNeedsColourFabMapModel)) needs.push_back("fabmap_colour_model");
      out.emplace_back(e.name, e.description, needs);
    }
    return out;
  });

  m.def(
      "_read_results",
      [](const std::string& path) {
        const std::vector<seqloc::ResultRow> rows = seqloc::read_results(path);
        const std::size_t n = rows.size();
        py::array_t<std::int64_t> query(n), frame(n);
        py::array_t<double> cost(n), confidence(n);
        py::array_t<bool> real(n), failed(n);
        py::list sequence, state;
        for (std::size_t i = 0; i < n; ++i) {
          const auto& r = rows[i];
          query.mutable_at(i) = static_cast<std::int64_t>(r.query);
          frame.mutable_at(i) = r.frame;
          cost.mutable_at(i) = r.failed ? std::nan("") : r.cost;
          confidence.mutable_at(i) = r.confidence < 0 ? std::nan("") : r.confidence;
          real.mutable_at(i) = r.real;
          failed.mutable_at(i) = r.failed;
          sequence.append(r.sequence);
          state.append(r.real ? "real" : "hidden");
        }
        py::dict d;
        d["query"] = query;
        d["sequence"] = sequence;
        d["frame"] = frame;
        d["state"] = state;
        d["real"] = real;
        d["cost"] = cost;
        d["confidence"] = confidence;
        d["failed"] = failed;
        return d;
      },
      py::arg("path"));

  // For the overhead benchmark (python/bench_overhead.py): the same calls timed in C++.
  m.def(
      "_time_cpp_codes",
      [](api::Localizer& l, py::array_t<std::uint8_t, py::array::c_style> codes) {
        const std::size_t rows = static_cast<std::size_t>(codes.shape(0));
        const std::size_t bytes = static_cast<std::size_t>(codes.shape(1));
        std::size_t matched = 0;
        const auto t0 = std::chrono::steady_clock::now();
        for (std::size_t r = 0; r < rows; ++r)
          matched += l.localize_code(api::Span<std::uint8_t>(codes.data(r, 0), bytes)).matched();
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return py::make_tuple(s, matched);
      },
      py::arg("localizer"), py::arg("codes"));
}
