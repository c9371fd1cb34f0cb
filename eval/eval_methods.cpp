#include "eval/eval_methods.hpp"

#include <algorithm>
#include <sstream>

#include "eval/eval_fabmap.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

// The run at the configured m alone (no sweep): its decisions' accuracy.
std::vector<AccuracyPoint> configured_point(const MethodInputs& in, const MethodRun& run) {
  return {{in.config->search.non_match_cost, accuracy_counts(*in.truth, run.decided)}};
}

MethodResult finish(const MethodInputs& in, MethodRun run, std::vector<AccuracyPoint> acc,
                    const std::string& name) {
  MethodResult r;
  r.run = std::move(run);
  r.run.name = name;
  r.report = make_report(*in.truth, r.run, std::move(acc), 200, in.config->search.non_match_cost);
  return r;
}

EvalMethod search_method(const std::string& name, SweptSearch search, const std::string& what) {
  EvalMethod m;
  m.name = name;
  m.description = what;
  m.search = search;
  m.run = [name, search](const MethodInputs& in) {
    MethodRun run = search == SweptSearch::Graph ? run_graph(*in.map, *in.queries, *in.config)
                                                 : run_exact(*in.map, *in.queries, *in.config);
    // Accuracy over m: one run per m (calibrate.hpp's grid over the default run's head
    // costs); without the sweep, the run at the configured m alone.
    std::vector<AccuracyPoint> acc =
        !in.options.sweep
            ? configured_point(in, run)
            : search_accuracy_over_m(*in.map, *in.queries, *in.config, *in.truth,
                                     m_grid(run.best, in.options.sweep_points,
                                            in.config->search.non_match_cost),
                                     search, {}, &run)
                  .points;
    return finish(in, std::move(run), std::move(acc), name);
  };
  m.run_matrix = [search](const MatrixCosts& c, const LocalizerConfig& cfg) {
    return search == SweptSearch::Graph ? run_graph_matrix(c, cfg) : run_exact_matrix(c, cfg);
  };
  return m;
}

EvalMethod baseline(const std::string& name, const std::string& what,
                    std::function<MethodRun(const MethodInputs&)> run) {
  EvalMethod m;
  m.name = name;
  m.description = what;
  m.run = [name, run = std::move(run)](const MethodInputs& in) {
    return finish(in, run(in), {}, name);
  };
  return m;
}

const FabMapWords& fabmap_words(const MethodInputs& in, FabMapStack stack,
                                const std::string& method) {
  if (!in.fabmap)
    throw make_error(method, std::string("needs a FAB-MAP model") +
                                 (stack == FabMapStack::Colour ? " of the colour-constant stack" : "") +
                                 " and the query drive's images (seqloc eval --fabmap-model)");
  return in.fabmap(stack);
}

EvalMethod fabmap_method(const std::string& name, FabMapStack stack, bool grouped,
                         const std::string& what) {
  EvalMethod m;
  m.name = name;
  m.description = what;
  m.needs = kNeedsDescriptors | kNeedsImages |
            (stack == FabMapStack::Colour ? kNeedsColourFabMapModel : kNeedsFabMapModel);
  m.run = [name, stack, grouped](const MethodInputs& in) {
    const FabMapWords& f = fabmap_words(in, stack, name);
    fabmap::FabMapConfig c = f.config;
    if (grouped) c.grouping = in.options.fabmap_group;
    return finish(in, run_fabmap_words(*in.map, f.map_words, f.query_words, f.model, c), {}, name);
  };
  return m;
}

EvalMethod graph_on_fabmap() {
  EvalMethod m;
  m.name = "graph-fabmap";
  m.description = "the graph search on FAB-MAP's -log p (single frames, grey model) as its costs";
  m.needs = kNeedsDescriptors | kNeedsImages | kNeedsFabMapModel;
  m.run = [name = m.name](const MethodInputs& in) {
    const FabMapWords& f = fabmap_words(in, FabMapStack::Grey, name);
    fabmap::FabMapConfig c = f.config;
    c.grouping = fabmap::Grouping{};
    const MatrixCosts costs = fabmap_matrix_costs(*in.map, f.map_words, f.query_words, f.model, c);
    MethodRun run = run_graph_matrix(*in.map, costs, *in.config);
    run.name = name;
    // Re-run per m like the graph.
    std::vector<AccuracyPoint> acc =
        !in.options.sweep
            ? configured_point(in, run)
            : accuracy_over_m(
                  *in.truth, *in.config,
                  m_grid(run.best, in.options.sweep_points, in.config->search.non_match_cost),
                  [&](const LocalizerConfig& cfg) { return run_graph_matrix(*in.map, costs, cfg); },
                  &run)
                  .points;
    return finish(in, std::move(run), std::move(acc), name);
  };
  return m;
}

std::vector<EvalMethod> make_registry() {
  std::vector<EvalMethod> r;
  r.push_back(search_method("graph", SweptSearch::Graph,
                            "seqloc's lazy graph search (the Localizer, with relocalization)"));
  r.push_back(search_method("exact", SweptSearch::Exact,
                            "the same costs and transitions by dynamic programming over every "
                            "frame (the lazy search's ceiling)"));
  r.push_back(baseline("fi", "exhaustive single image: the best map frame over every frame",
                       [](const MethodInputs& in) {
                         return run_fi(*in.map, *in.queries, in.config->float_metric);
                       }));
  r.push_back(baseline("ablem", "ABLE-M: sequences of L frames (--ablem-length), binary descriptors",
                       [](const MethodInputs& in) {
                         return run_ablem(*in.map, *in.queries, in.options.ablem_length);
                       }));
  r.push_back(baseline("seqslam",
                       "SeqSLAM: contrast-enhanced difference matrix, straight trajectories "
                       "(--seqslam-ds, --seqslam-online)",
                       [](const MethodInputs& in) {
                         SeqSlamConfig s;
                         s.ds = in.options.seqslam_ds;
                         s.centred = !in.options.seqslam_online;
                         return run_seqslam(*in.map, *in.queries, s, in.config->float_metric);
                       }));
  r.push_back(fabmap_method("fabmap", FabMapStack::Grey, false,
                            "FAB-MAP 2.0 on the images' words, the config's grouping"));
  r.push_back(fabmap_method("fabmap-group", FabMapStack::Grey, true,
                            "FAB-MAP 2.0 with places of N frames (--fabmap-group N:T)"));
  r.push_back(fabmap_method("fabmap-colour", FabMapStack::Colour, false,
                            "FAB-MAP 2.0 with the colour-constant model"));
  r.push_back(fabmap_method("fabmap-colour-group", FabMapStack::Colour, true,
                            "FAB-MAP 2.0 with the colour-constant model, places of N frames"));
  r.push_back(graph_on_fabmap());
  return r;
}

std::string needs_text(const EvalMethod& m) {
  std::string s = "descriptors";
  if (m.has_need(kNeedsImages)) s += ", images";
  if (m.has_need(kNeedsFabMapModel)) s += ", FAB-MAP model";
  if (m.has_need(kNeedsColourFabMapModel)) s += ", colour FAB-MAP model";
  return s;
}

}  // namespace

const std::vector<EvalMethod>& eval_methods() {
  static const std::vector<EvalMethod> registry = make_registry();
  return registry;
}

std::string eval_method_names(const std::function<bool(const EvalMethod&)>& keep) {
  std::string s;
  for (const EvalMethod& m : eval_methods())
    if (!keep || keep(m)) s += (s.empty() ? "" : ", ") + m.name;
  return s;
}

const EvalMethod& eval_method(const std::string& name, const std::string& where) {
  for (const EvalMethod& m : eval_methods())
    if (m.name == name) return m;
  throw make_error(where, "unknown method '" + name + "' (registered: " + eval_method_names() + ")");
}

std::vector<std::string> default_eval_methods() {
  std::vector<std::string> names;
  for (const EvalMethod& m : eval_methods())
    if (m.needs == kNeedsDescriptors) names.push_back(m.name);
  return names;
}

std::string eval_methods_table() {
  std::size_t width = 0;
  for (const EvalMethod& m : eval_methods()) width = std::max(width, m.name.size());
  std::ostringstream out;
  for (const EvalMethod& m : eval_methods()) {
    out << m.name << std::string(width + 2 - m.name.size(), ' ') << m.description << " (needs "
        << needs_text(m) << (m.run_matrix ? "; also on --matrix" : "") << ")\n";
  }
  return out.str();
}

MethodResult run_eval_method(const EvalMethod& method, const MethodInputs& in) {
  if (!in.map || !in.queries || !in.config || !in.truth)
    throw make_error(method.name, "needs a map, query descriptors, a config and ground truth");
  return method.run(in);
}

MethodResult run_eval_method(const std::string& method, const MethodInputs& in) {
  return run_eval_method(eval_method(method), in);
}

MethodResult run_eval_method_on_matrix(const EvalMethod& method, const MatrixCosts& costs,
                                       const LocalizerConfig& cfg, const GroundTruth& gt,
                                       const MethodOptions& o) {
  if (!method.run_matrix)
    throw make_error(method.name, "cannot run on a matrix (" +
                                      eval_method_names([](const EvalMethod& m) {
                                        return static_cast<bool>(m.run_matrix);
                                      }) +
                                      " can)");
  MethodResult r;
  r.run = method.run_matrix(costs, cfg);
  std::vector<AccuracyPoint> acc =
      !o.sweep ? std::vector<AccuracyPoint>{{cfg.search.non_match_cost,
                                             accuracy_counts(gt, r.run.decided)}}
               : accuracy_over_m(gt, cfg,
                                 m_grid(r.run.best, o.sweep_points, cfg.search.non_match_cost),
                                 [&](const LocalizerConfig& c) { return method.run_matrix(costs, c); },
                                 &r.run)
                     .points;
  r.report = make_report(gt, r.run, std::move(acc), 200, cfg.search.non_match_cost);
  return r;
}

MethodRun run_search_once(const EvalMethod& method, const Map& map,
                          const DescriptorMatrix& queries, const LocalizerConfig& cfg) {
  if (!method.search)
    throw make_error(method.name, "is not a search (" +
                                      eval_method_names([](const EvalMethod& m) {
                                        return m.search.has_value();
                                      }) +
                                      " are)");
  return *method.search == SweptSearch::Graph ? run_graph(map, queries, cfg)
                                              : run_exact(map, queries, cfg);
}

}  // namespace seqloc
