#!/usr/bin/python3
"""Regenerates docs/results.md (and its pictures in docs/results/) from ../shared/data.

Run through scripts/results.sh, which builds seqloc first. Every number in the page comes
from the seqloc commands this script runs (build-map, eval, calibrate, fabmap train); the
words that compare methods are written from those numbers, so they stay true when the
numbers change. Debian's python3 only (no packages beyond the standard library).
"""
import argparse
import datetime
import json
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(cmd, log, may_fail=False):
    """Runs a seqloc command, its output into `log`; stops with the log's tail on failure,
    or with may_fail returns seqloc's error line (None when it succeeded)."""
    with open(log, "w") as out:
        p = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT)
    if p.returncode != 0:
        with open(log) as f:
            text = f.read()
        if may_fail:
            errors = [l for l in text.splitlines() if "error" in l]
            return errors[-1] if errors else text[-300:]
        sys.exit("results: failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), text[-3000:]))
    return None


def fmt(v, d=3):
    if v is None:
        return "-"
    return "%.*f" % (d, v)


class Dataset:
    def __init__(self, key, title, map_drive, query, gt, ablem_lengths, note, robust=()):
        self.key, self.title, self.map_drive, self.query = key, title, map_drive, query
        self.gt, self.ablem_lengths, self.note = gt, ablem_lengths, note
        self.robust = list(robust)  # extra eval options of the first eval (--speeds ...)
        self.methods = []  # (label, method dict, report)
        self.reports = []
        self.calibration = None
        self.fabmap = []


def method_row(label, m):
    r = m["recall_at_n"]
    t = m["time_per_query_s"]
    cm = m.get("at_configured_m")
    reloc = m.get("candidate_evaluations_per_query", 0)
    evals = ("%.0f" % m["evaluations_per_query"] + (" (%.0f)" % reloc if reloc else "")
             if m["evaluations_per_query"] > 0 else "-")
    return "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
        label, fmt(m["best_accuracy"]), fmt(m["best_m"], 2), fmt(cm["accuracy"]) if cm else "-",
        fmt(m["pr"]["auc"]), fmt(m["pr"]["recall_at_100_precision"]),
        fmt(r["1"]["drop"]), fmt(r["5"]["drop"]), fmt(r["10"]["drop"]), fmt(r["20"]["drop"]),
        fmt(m["at_least_one"]["auc"]), fmt(t["median"] * 1e3, 3), fmt(t["p99"] * 1e3, 3), evals)


HEADER = ("| method | best acc | at m | acc at config m | PR AUC | R@100%P | R@1 | R@5 | R@10 | "
          "R@20 | at-least-one AUC | ms/query median | p99 | evals/query (reloc) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def best_other(ds, key, exclude=("graph", "graph-fabmap")):
    # graph-fabmap is seqloc's own search on other costs: fabmap_words() compares it.
    """The method (label, value) with the highest `key` among those not excluded."""
    best = None
    for label, m, _ in ds.methods:
        if m["name"] in exclude:
            continue
        v = key(m)
        if v is not None and (best is None or v > best[1]):
            best = (label, v)
    return best


def words(ds):
    """Comparisons computed from the numbers: where the graph search wins and where it loses."""
    g = next(m for _, m, _ in ds.methods if m["name"] == "graph")
    fi = next(m for _, m, _ in ds.methods if m["name"] == "fi")
    out = []
    da = g["best_accuracy"] - fi["best_accuracy"]
    dauc = g["pr"]["auc"] - fi["pr"]["auc"]
    verdict = "beats" if da > 0 and dauc > 0 else "does NOT beat"
    out.append("- **Graph search against exhaustive single-image search (fi)**: the graph %s it: "
               "best accuracy %s vs %s (%+.3f), PR AUC %s vs %s (%+.3f)." % (
                   verdict, fmt(g["best_accuracy"]), fmt(fi["best_accuracy"]), da,
                   fmt(g["pr"]["auc"]), fmt(fi["pr"]["auc"]), dauc))
    metrics = [("best accuracy", lambda m: m["best_accuracy"]),
               ("PR AUC", lambda m: m["pr"]["auc"]),
               ("recall at 100% precision", lambda m: m["pr"]["recall_at_100_precision"]),
               ("R@1", lambda m: m["recall_at_n"]["1"]["drop"]),
               ("R@20", lambda m: m["recall_at_n"]["20"]["drop"]),
               ("at-least-one AUC", lambda m: m["at_least_one"]["auc"])]
    wins, ties, losses = [], [], []
    for name, key in metrics:
        other = best_other(ds, key)
        gv = key(g)
        if other is None or gv is None:
            continue
        if abs(gv - other[1]) < 5e-4:  # equal at the table's three decimals
            ties.append("%s (%s, with %s)" % (name, fmt(gv), other[0]))
        elif gv > other[1]:
            wins.append("%s (%s; next %s %s)" % (name, fmt(gv), other[0], fmt(other[1])))
        else:
            losses.append("%s: %s %s against the graph's %s" % (name, other[0], fmt(other[1]), fmt(gv)))
    if wins:
        out.append("- **Where the graph search is first**: " + "; ".join(wins) + ".")
    if ties:
        out.append("- **Where it ties**: " + "; ".join(ties) + ".")
    if losses:
        out.append("- **Where another method is better**: " + "; ".join(losses) + ".")
    r = g["recall_at_n"]
    out.append("- **Recall@N of the graph search**: R@1 %s, R@5 %s, R@20 %s: the correct frame "
               "is among the search's %s hypotheses on %s of the queries." % (
                   fmt(r["1"]["drop"]), fmt(r["5"]["drop"]), fmt(r["20"]["drop"]), "20",
                   fmt(r["20"]["drop"])))
    for r in ds.reports:
        lve = r.get("lazy_vs_exact")
        if lve:
            out.append("- **Lazy against exact search** (same costs and rules, every frame): the "
                       "lazy search gives the exact search's online answer on %.1f%% of queries, "
                       "%.1f%% of its best accuracy, with %.1f%% of its cost evaluations: "
                       "%.1f%% by the search itself, the rest by the relocalization scans of the "
                       "exact candidate index (every map frame, every second query)." % (
                           100 * lve["agreement"], 100 * lve["accuracy_ratio"],
                           100 * lve["evaluation_fraction"], 100 * lve["search_evaluation_fraction"]))
            break
    gt = g["time_per_query_s"]
    ex = next((m for _, m, _ in ds.methods if m["name"] == "exact"), None)
    if ex:
        out.append("- **Time**: graph %s ms median, %s ms p99 per query; the exact search %s ms "
                   "median (%.1fx the graph's)." % (
                       fmt(gt["median"] * 1e3), fmt(gt["p99"] * 1e3), fmt(ex["time_per_query_s"]["median"] * 1e3),
                       ex["time_per_query_s"]["median"] / max(gt["median"], 1e-12)))
    return out


def fabmap_words(ds):
    by = {m["name"]: m for _, m, _ in ds.methods}
    if "fabmap" not in by:
        return []
    f, fi, g = by["fabmap"], by["fi"], by["graph"]

    def cmp(a, b):
        d = a["best_accuracy"] - b["best_accuracy"]
        return "%s vs %s (%+.3f)" % (fmt(a["best_accuracy"]), fmt(b["best_accuracy"]), d)
    out = ["- **FAB-MAP 2.0** (local KAZE words, Chow-Liu tree, one image a place): against the "
           "exhaustive LDB search fi, best accuracy %s; against the graph search %s." % (cmp(f, fi), cmp(f, g))]
    if "fabmap-group" in by:
        out.append("  - Grouping 5 frames into a place (words seen at least twice) against single "
                   "frames: %s (PR AUC %s vs %s)." % (
                       cmp(by["fabmap-group"], f), fmt(by["fabmap-group"]["pr"]["auc"]), fmt(f["pr"]["auc"])))
    if "fabmap-colour" in by:
        out.append("  - The colour-constant stack (grey + two log-chromaticity channels, a "
                   "vocabulary each) against grey alone: %s." % cmp(by["fabmap-colour"], f))
    if "fabmap-colour-group" in by:
        out.append("  - Both (stack and grouping) against grey single frames: %s." % cmp(by["fabmap-colour-group"], f))
    if "graph-fabmap" in by:
        gf = by["graph-fabmap"]
        out.append("  - The graph search run on FAB-MAP's -log p instead of LDB distances: %s "
                   "against FAB-MAP alone, %s against the graph on LDB (PR AUC %s vs %s)." % (
                       cmp(gf, f), cmp(gf, g), fmt(gf["pr"]["auc"]), fmt(g["pr"]["auc"])))
    return out


def calibration_words(c):
    if c is None:
        return []
    w, b = c["with_truth"], c["without_truth"]
    return ["- **Calibration** (`seqloc calibrate`): with the ground truth the best m is %s "
            "(accuracy %s; within 0.01 of it for m in [%s, %s]); the configured m = %s gives %s. "
            "Without ground truth (head costs of the drive forwards vs backwards, off-map share "
            "0.1) it chooses m = %s, which gives %s; the two cost samples separate with "
            "P(on < off) = %s." % (
                fmt(w["m"], 2), fmt(w["accuracy"]), fmt(w["range"][0], 2), fmt(w["range"][1], 2),
                fmt(c["configured_m"], 2), fmt(w["configured_accuracy"]), fmt(b["m"], 2),
                fmt(w["without_truth_accuracy"]), fmt(b["separation"]))]


ROBUST_HEADER = ("| stream | method | queries | off map | online accuracy | off-map answered "
                 "\"no match\" | the detour's own \"no match\" | on-map right | returns | "
                 "queries to recover (mean / max) | a sequence detector at its false alarms "
                 "(window) | PR AUC | R@100%P |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|")


# Four detours of 200 queries on the map of summer 1-1200, each replaced by winter 1201-1400
# (a part of the line the map does not hold): returns to the map at four places. 700:900 is
# the stream; the others check that its return is not a lucky place.
DETOURS = "150:350,400:600,700:900,950:1150"


def detour_words(stream):
    """'detour 700:900' -> 'detour: queries 701-900 = winter 1201-1400'."""
    a, b = stream.split(" ", 1)[1].split(":")
    return "detour: queries %d-%s = winter 1201-%d" % (int(a) + 1, b, 1200 + int(b) - int(a))


def robust_rows(report, label):
    """The robustness rows of one eval's report.json as (label of the stream, row)."""
    out = []
    for r in report.get("robustness", []):
        s = r["stream"]
        out.append((label(s), r))
    return out


def robust_row(stream, r):
    rec = "-" if not r["returns"] else "%s / %d%s" % (
        fmt(r["recover_mean"], 1), r["recover_max"],
        " (%d unrecovered)" % r["unrecovered"] if r["unrecovered"] else "")
    ref = "-" if r.get("reference_recover") is None else "%s (%d)" % (
        fmt(r["reference_recover"], 1), r["reference_window"])
    return "| %s | %s | %d | %d | %s | %s | %s | %s | %d | %s | %s | %s | %s |" % (
        stream, r["method"], r["queries"], r["off_map"], fmt(r["accuracy"]),
        fmt(r["off_map_no_match"]), fmt(r.get("detour_no_match")), fmt(r["on_map_right"]),
        r["returns"], rec, ref,
        fmt(r["pr_auc"]), fmt(r["recall_at_100_precision"]))


def robustness_words(rows):
    """Where the searches hold and where they do not, computed from the rows."""
    out = []
    for method in ("graph", "exact"):
        mine = [(s, r) for s, r in rows if r["method"] == method]
        if not mine:
            continue
        worst = min(mine, key=lambda x: x[1]["accuracy"])
        off = [(s, r) for s, r in mine if r["off_map_no_match"] is not None]
        text = "- **%s**: online accuracy from %s (%s) to %s" % (
            method, fmt(worst[1]["accuracy"]), worst[0], fmt(max(r["accuracy"] for _, r in mine)))
        if off:
            lo = min(off, key=lambda x: x[1]["off_map_no_match"])
            text += "; off-map queries answered \"no match\": as few as %s (%s)" % (
                fmt(lo[1]["off_map_no_match"]), lo[0])
        rec = [(s, r) for s, r in mine if r["returns"]]
        if rec:
            slow = max(rec, key=lambda x: x[1]["recover_max"])
            text += "; back on the map after at most %d queries (%s)" % (slow[1]["recover_max"], slow[0])
            refs = [(r["recover_mean"], r["reference_recover"]) for _, r in rec
                    if r.get("reference_recover") is not None]
            if refs:
                text += ("; where a plain sequence detector at the same false alarms is measured, "
                         "it takes %s of the returns' queries against the search's %s, and the "
                         "search is as soon or sooner on %d of %d" % (
                             ", ".join(fmt(b, 0) for _, b in refs),
                             ", ".join(fmt(m, 0) for m, _ in refs),
                             sum(1 for m, b in refs if m <= b), len(refs)))
        out.append(text + ".")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seqloc", default=os.path.join(ROOT, "build", "apps", "seqloc"))
    ap.add_argument("--shared", default=os.path.join(os.path.dirname(ROOT), "shared"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "results"))
    ap.add_argument("--docs", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--config", default=os.path.join(ROOT, "configs", "default.yaml"))
    ap.add_argument("--fabmap-sets", default="nordland,corridor",
                    help="data sets on which FAB-MAP runs (comma-separated; empty = none)")
    a = ap.parse_args()
    fab_sets = [x for x in a.fabmap_sets.split(",") if x]
    data = os.path.join(a.shared, "data")
    if not os.path.isdir(data):
        sys.exit("results: no %s (the shared data folder must sit beside the project)" % data)
    S = [a.seqloc]
    os.makedirs(a.work, exist_ok=True)
    nord = os.path.join(data, "nordland_summer_winter")
    cor = os.path.join(data, "corridor")
    sets = [
        Dataset("nordland", "Nordland: summer map, winter query",
                "summer=" + os.path.join(nord, "summer"), os.path.join(nord, "winter"), ["--gt", "align:1"],
                [300, 80],
                "1788 winter queries against 1788 summer frames (64x32 grey), correct = the same "
                "frame +-1; every query has a match, so \"no match\" is never right here.",
                robust=["--speeds", "0.5,1.5,2,3"]),
        Dataset("corridor", "Corridor: reference traversal map, shifted query traversal",
                "ref=" + os.path.join(cor, "ref"), os.path.join(cor, "query"),
                ["--gt", os.path.join(cor, "ground_truth.csv")], [10],
                "111 queries against 111 reference frames (160x120 colour), correct = the listed "
                "matching set (reference k-2 .. k+2)."),
    ]
    step = 0
    for ds in sets:
        w = os.path.join(a.work, ds.key)
        os.makedirs(w, exist_ok=True)
        mp = os.path.join(w, "map")
        step += 1
        print("[%d] %s: map" % (step, ds.key), flush=True)
        if os.path.exists(mp):
            shutil.rmtree(mp)
        run(S + ["build-map", "--config", a.config, "--drive", ds.map_drive, "--out", mp],
            os.path.join(w, "build-map.log"))
        for i, L in enumerate(ds.ablem_lengths):
            out = os.path.join(w, "eval" if i == 0 else "eval_ablem%d" % L)
            methods = "graph,exact,fi,ablem,seqslam" if i == 0 else "ablem"
            print("[%d] %s: eval %s (ABLE-M L = %d)" % (step, ds.key, methods, L), flush=True)
            run(S + ["eval", "--map", mp, "--query", ds.query, "--config", a.config] + ds.gt +
                ["--methods", methods, "--ablem-length", str(L), "--matrix-side", "500",
                 "--matrix-jpeg", "--out", out] + (ds.robust if i == 0 else []), out + ".log")
            with open(os.path.join(out, "report.json")) as f:
                rep = json.load(f)
            ds.reports.append(rep)
            for name, m in rep["methods"].items():
                m["name"] = name
                label = "ablem (L = %d)" % L if name == "ablem" else (
                    "seqslam (centred)" if name == "seqslam" else name)
                ds.methods.append((label, m, rep))
        if ds.key in fab_sets:
            # FAB-MAP trains on the map drive (the test drive is the query): the plain grey
            # model and the colour-constant stack's, then all three variants in one eval.
            models = []
            for name, cfg in (("grey", "fabmap.yaml"), ("stack", "fabmap-stack.yaml")):
                model = os.path.join(w, name + ".fabmap")
                print("[%d] %s: fabmap train (%s)" % (step, ds.key, name), flush=True)
                err = run(S + ["fabmap", "train", "--images", ds.map_drive.split("=", 1)[1], "--config",
                               os.path.join(ROOT, "configs", cfg), "--out", model],
                          os.path.join(w, "fabmap-train-%s.log" % name), may_fail=name == "stack")
                if err:
                    ds.fabmap.append("- **FAB-MAP on the colour-constant stack could not run here**: "
                                     "training said `%s`." % err.strip())
                else:
                    models.append((model, os.path.join(ROOT, "configs", cfg)))
            out = os.path.join(w, "eval_fabmap")
            methods = "fabmap,fabmap-group,graph-fabmap" + (
                ",fabmap-colour,fabmap-colour-group" if len(models) > 1 else "")
            print("[%d] %s: eval %s" % (step, ds.key, methods), flush=True)
            colour = (["--fabmap-colour-model", models[1][0], "--fabmap-colour-config", models[1][1]]
                      if len(models) > 1 else [])
            run(S + ["eval", "--map", mp, "--query", ds.query, "--config", a.config] + ds.gt +
                ["--methods", methods, "--fabmap-model", models[0][0], "--fabmap-config",
                 models[0][1]] + colour + ["--matrix-side", "500", "--matrix-jpeg", "--out", out],
                out + ".log")
            with open(os.path.join(out, "report.json")) as f:
                rep = json.load(f)
            ds.reports.append(rep)
            labels = {"fabmap": "fabmap (grey)", "fabmap-group": "fabmap grouped (5 frames, 2 sightings)",
                      "fabmap-colour": "fabmap colour-constant stack",
                      "fabmap-colour-group": "fabmap colour stack, grouped",
                      "graph-fabmap": "graph on FAB-MAP costs (-log p)"}
            for name, m in rep["methods"].items():
                m["name"] = name
                ds.methods.append((labels.get(name, name), m, rep))
        print("[%d] %s: calibrate" % (step, ds.key), flush=True)
        cj = os.path.join(w, "calibrate.json")
        run(S + ["calibrate", "--map", mp, "--query", ds.query, "--config", a.config] + ds.gt +
            ["--json", cj], os.path.join(w, "calibrate.log"))
        with open(cj) as f:
            ds.calibration = json.load(f)

    # Robustness: Nordland at other speeds (rows of the first Nordland eval), a map of only
    # part of the line with the whole winter drive and a detour, and the synthetic matrix.
    robust = robust_rows(sets[0].reports[0], lambda st: "Nordland, " + (
        "speed 1" if st == "plain" else st))
    step += 1
    w = os.path.join(a.work, "nordland_part")
    os.makedirs(w, exist_ok=True)
    summer = sorted(os.listdir(os.path.join(nord, "summer")))
    winter = sorted(os.listdir(os.path.join(nord, "winter")))
    with open(os.path.join(w, "summer_1-1200.txt"), "w") as f:
        f.write("".join(os.path.join(nord, "summer", x) + "\n" for x in summer[:1200]))
    with open(os.path.join(w, "winter_1201-1400.txt"), "w") as f:
        f.write("".join(os.path.join(nord, "winter", x) + "\n" for x in winter[1200:1400]))
    mp = os.path.join(w, "map")
    if os.path.exists(mp):
        shutil.rmtree(mp)
    print("[%d] robustness: map of summer 1-1200, winter 1-1788 (and a detour)" % step, flush=True)
    run(S + ["build-map", "--config", a.config, "--drive",
             "summer=" + os.path.join(w, "summer_1-1200.txt"), "--out", mp],
        os.path.join(w, "build-map.log"))
    out = os.path.join(w, "eval")
    run(S + ["eval", "--map", mp, "--query", os.path.join(nord, "winter"), "--config", a.config,
             "--gt", "align:1", "--methods", "graph,exact", "--no-sweep", "--detour", DETOURS,
             "--detour-images", os.path.join(w, "winter_1201-1400.txt"), "--matrix-side", "500",
             "--matrix-jpeg", "--out", out], out + ".log")
    with open(os.path.join(out, "report.json")) as f:
        robust += robust_rows(json.load(f), lambda st: (
            "Nordland, map summer 1-1200, winter 1-1788" if st == "plain" else
            "Nordland, map summer 1-1200, winter 1-1788, " + detour_words(st)))
    step += 1
    w = os.path.join(a.work, "synth_matrix")
    print("[%d] robustness: synthetic 2000 x 10,000 similarity matrix" % step, flush=True)
    run(S + ["synth", "matrix", "--out", w], os.path.join(a.work, "synth_matrix.log"))
    out = os.path.join(a.work, "synth_matrix_eval")
    run(S + ["eval", "--matrix", os.path.join(w, "similarity.npy"), "--matrix-values", "similarity",
             "--gt", os.path.join(w, "truth.csv"), "--config", a.config, "--methods", "graph,exact",
             "--no-sweep", "--matrix-side", "500", "--matrix-jpeg", "--out", out], out + ".log")
    with open(os.path.join(out, "report.json")) as f:
        robust += robust_rows(json.load(f), lambda st: "synthetic matrix" + ("" if st == "plain" else ", " + st))

    # Pictures of the first eval of each data set.
    pics = os.path.join(a.docs, "results")
    for ds in sets:
        d = os.path.join(pics, ds.key)
        os.makedirs(d, exist_ok=True)
        for p in ("pr.png", "accuracy.png", "matrix.jpg"):
            shutil.copyfile(os.path.join(a.work, ds.key, "eval", p), os.path.join(d, p))

    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip() or "unknown"
    rep0 = sets[0].reports[0]
    lines = ["# Results", "",
             "Generated by `scripts/results.sh` from `../shared/data` (commit %s, %s, %s). Do not "
             "edit by hand: change the script and run it again." % (
                 commit, datetime.date.today().isoformat(), rep0["machine"]), "",
             "Descriptors: %s for every method but FAB-MAP (local features); search config: "
             "`configs/default.yaml`. Definitions: `docs/evaluation.md` (accuracy is paper 001's "
             "with a wrong answer counting 0.5 FP + 0.5 FN, best over the non-match cost m; "
             "PR on the single best match per query; Recall@N drops queries without truth; time "
             "is the method's own work per query, descriptors computed beforehand)." % rep0["descriptor"], ""]
    for ds in sets:
        lines += ["## " + ds.title, "", ds.note, "", HEADER]
        for label, m, _ in ds.methods:
            lines.append(method_row(label, m))
        lines += [""] + words(ds) + fabmap_words(ds) + ds.fabmap + calibration_words(ds.calibration) + [""]
        lines += ["![precision-recall](results/%s/pr.png)" % ds.key, "",
                  "![accuracy against m](results/%s/accuracy.png)" % ds.key, "",
                  "![cost matrix with each method's answers; truth in green](results/%s/matrix.jpg)" % ds.key, ""]
    lines += ["## Robustness: speed, off the map, the synthetic matrix", "",
              "The searches at the configured m (no sweep) on streams derived from the drives "
              "(`seqloc eval --speeds`, `--detour`; definitions in `docs/evaluation.md`): Nordland's "
              "winter drive played at other speeds (query k = winter frame floor(k * s), truth "
              "carried along); a map of summer frames 1-1200 with the whole winter drive as query "
              "(winter 1201-1788 lie beyond the map, so they have no truth), once as it is and once "
              "with queries 701-900 replaced by winter frames 1201-1400 (a part of the line the map "
              "does not hold); and the synthetic 2000 x 10,000 similarity matrix of `seqloc synth "
              "matrix` (background N(0.3, 0.05), path N(0.8, 0.03) with +-1 neighbours N(0.55, 0.05), "
              "speed U(0.8, 1.2) in segments of 50-150 queries, from reference 500, queries 800-999 "
              "off the map, then from reference 6000). PR AUC and R@100%P rank the answers by "
              "confidence (a real answer 1 - confidence, a hidden one 1 + confidence).", "",
              ROBUST_HEADER] + [robust_row(st, r) for st, r in robust] + [""] + robustness_words(robust) + [""]
    lines += ["## What the numbers say", ""] + HONEST + [""]
    md = "\n".join(lines)
    tmp = os.path.join(a.docs, ".results.md.tmp")
    with open(tmp, "w") as f:
        f.write(md)
    os.replace(tmp, os.path.join(a.docs, "results.md"))
    print("wrote %s and %s/" % (os.path.join(a.docs, "results.md"), pics))


# The parts of the reading that do not change with a rerun (how the methods work), kept
# apart from the computed comparisons above.
HONEST = [
    "- Exhaustive single-image search (fi) is near chance on Nordland (the field reports "
    "0.07-0.12 for one LDB image): one 64x32 winter frame does not identify a summer frame. "
    "Every sequence method is far above it; this is the gap the graph search exists for.",
    "- ABLE-M answers only from its L-th query on (it needs a full sequence), so its best "
    "accuracy is capped at (queries - L + 1) / queries. With a long L (300 on Nordland) every "
    "answer it gives is right (R@100%P equals its recall); a shorter L answers earlier but "
    "errs more.",
    "- FAB-MAP answers from one image (or one group of 5) with no motion model, so it sits "
    "with fi among the single-image methods; paper 002's gains from grouping and from the "
    "colour-constant stack are what it is here to reproduce. Nordland's images are grey "
    "stored as RGB (R = G = B), so their log-chromaticity channels are flat: the colour stack "
    "finds no keypoints in them and cannot be trained, so Nordland has no colour-stack row. "
    "Grouped FAB-MAP answers a query only when its group of 5 is complete, so it is not "
    "online either. It has no evals/query: it scores words through an inverted index, not "
    "frame costs.",
    "- SeqSLAM runs centred, as the original: a query's answer uses d_s/2 later queries, so it "
    "is not an online method; the graph search, the exact search and ABLE-M are online.",
    "- The graph search's accuracy at the configured m is below its best: m = 1.5 was chosen "
    "for drives with off-map stretches; on these data sets every query has a match, so a "
    "larger m (never \"no match\") scores best. `seqloc calibrate` finds that m from the truth.",
    "- The graph and exact searches rank their hypotheses for Recall@N and the at-least-one "
    "metric: the paths they hold after the query, best first. Many of those are neighbours "
    "of the best path with low node costs, and the at-least-one metric scores every ranked "
    "match by its node cost, so its AUC is low for them where a method whose ranked list is "
    "of independent matches (ABLE-M) scores higher.",
]

if __name__ == "__main__":
    main()
