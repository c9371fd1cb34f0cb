import json

import numpy as np
import pytest

import seqloc
from conftest import CONFIG, noisy, route


def without_times(methods):
    out = {}
    for name, m in methods.items():
        out[name] = {k: v for k, v in m.items() if k != "time_per_query_s"}
    return out


def test_metrics_are_the_cli_eval_numbers(tmp_path, cli):
    day = route(250, 31)
    rain = noisy(day, 70, 32)
    np.save(tmp_path / "day.npy", day)
    np.save(tmp_path / "rain.npy", rain)
    cli("build-map", "--config", CONFIG, "--external", "--drive", f"day={tmp_path / 'day.npy'}", "--out", tmp_path / "map")
    cli("eval", "--config", CONFIG, "--map", tmp_path / "map", "--query", tmp_path / "rain.npy", "--gt", "align:1",
        "--methods", "graph,fi,ablem", "--ablem-length", "20", "--out", tmp_path / "ev")
    want = json.loads((tmp_path / "ev" / "report.json").read_text())
    m = seqloc.Map.load(str(tmp_path / "map"))
    got = seqloc.evaluate(m, rain, seqloc.load_config(CONFIG), methods=["graph", "fi"], gt="align:1")
    assert got["queries"] == 250 and got["queries_with_truth"] == want["queries_with_truth"]
    assert got["ground_truth"] == want["ground_truth"]
    assert without_times(got["methods"]) == without_times({k: want["methods"][k] for k in ("graph", "fi")})
    assert got["methods"]["graph"]["best_accuracy"] > 0.9
    # A path of descriptors works as the CLI's --query does.
    by_path = seqloc.evaluate(m, tmp_path / "rain.npy", seqloc.load_config(CONFIG), methods=["fi"])
    assert without_times(by_path["methods"]) == without_times({"fi": want["methods"]["fi"]})


def test_bad_method_and_truth_are_errors():
    m = seqloc.Map.from_arrays({"day": route(30, 1)})
    with pytest.raises(seqloc.Error, match="unknown method 'netvlad'"):
        seqloc.evaluate(m, route(30, 1), methods=["netvlad"])
    with pytest.raises(seqloc.Error, match="/nonexistent.csv"):
        seqloc.evaluate(m, route(30, 1), gt="/nonexistent.csv")


def test_read_results_reads_the_cli_csv(tmp_path, cli):
    day = route(120, 41)
    np.save(tmp_path / "day.npy", day)
    np.save(tmp_path / "q.npy", noisy(day, 40, 42))
    cli("build-map", "--config", CONFIG, "--external", "--drive", f"day={tmp_path / 'day.npy'}", "--out", tmp_path / "map")
    cli("localize", "--config", CONFIG, "--map", tmp_path / "map", "--query", tmp_path / "q.npy", "--out", tmp_path / "r.csv")
    r = seqloc.read_results(tmp_path / "r.csv")
    assert list(r["query"]) == list(range(120))
    lines = (tmp_path / "r.csv").read_text().splitlines()[1:]
    for i, line in enumerate(lines):
        f = line.split(",")
        assert r["sequence"][i] == f[1] and r["state"][i] == f[3]
        assert r["frame"][i] == (int(f[2]) if f[2] else -1)
        assert r["cost"][i] == float(f[4]) and r["confidence"][i] == float(f[8])
    final = seqloc.read_results(tmp_path / "r.final.csv")
    assert len(final["query"]) == 120
    (tmp_path / "bad.csv").write_text("query,sequence\n")
    with pytest.raises(seqloc.Error, match=r"bad.csv: line 1: expected the header"):
        seqloc.read_results(tmp_path / "bad.csv")


def test_evaluation_methods_is_the_registry_and_fabmap_needs_a_model(cli):
    methods = seqloc.evaluation_methods()
    # The CLI's --list-methods prints the same registry, one line per method, in order.
    listed = [line.split()[0] for line in cli("eval", "--list-methods").splitlines() if line.strip()]
    assert list(methods) == listed
    assert {"graph", "exact", "fi", "ablem", "seqslam", "fabmap", "graph-fabmap"} <= set(methods)
    assert methods["fi"]["needs"] == ["descriptors"]
    assert "fabmap_model" in methods["fabmap"]["needs"]
    m = seqloc.Map.from_arrays({"day": route(30, 1)})
    with pytest.raises(seqloc.Error, match="registered: graph, exact"):
        seqloc.evaluate(m, route(30, 1), methods=["netvlad"])
    with pytest.raises(seqloc.Error, match="fabmap: needs a FAB-MAP model"):
        seqloc.evaluate(m, route(30, 1), methods=["fabmap"])
