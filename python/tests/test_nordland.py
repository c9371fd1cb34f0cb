# Nordland winter against a summer map, through Python, frame by frame from the image files:
# the same answers as `seqloc localize`, every column of both results files, as text.
import os

import numpy as np
import pytest

import seqloc
from conftest import SHARED, SOURCE

DATA = os.path.join(SHARED, "data", "nordland_summer_winter")
pytestmark = pytest.mark.skipif(not os.path.isdir(DATA), reason=f"no real data at {DATA}")


def row(a, online):
    """An Answer as the results CSV writes it (engine/results.cpp)."""
    head = f"{a.query},{a.sequence},{a.frame},real" if a.matched else f"{a.query},,,hidden"
    tail = f"{int(a.lost)},{int(a.relocalized)},{a.evaluations}" if online else ",,"
    return f"{head},{a.cost:.6g},{tail},{a.confidence:.4f}"


def test_nordland_through_python_is_the_cli(tmp_path, cli):
    config_file = f"{SOURCE}/configs/default.yaml"
    summer, winter = os.path.join(DATA, "summer"), os.path.join(DATA, "winter")
    cli("build-map", "--config", config_file, "--drive", f"summer={summer}", "--out", tmp_path / "map")
    cli("localize", "--map", tmp_path / "map", "--query", winter, "--config", config_file,
        "--out", tmp_path / "r.csv")
    want = (tmp_path / "r.csv").read_text().splitlines()[1:]
    want_final = (tmp_path / "r.final.csv").read_text().splitlines()[1:]

    config = seqloc.load_config(config_file)
    # The map built through Python holds the CLI's descriptors.
    built = seqloc.Map.build(config, {"summer": summer})
    m = seqloc.Map.load(str(tmp_path / "map"))
    assert np.array_equal(built.descriptors(0), m.descriptors(0))
    loc = seqloc.Localizer(m, config)
    got, final = [], []
    for name in sorted(os.listdir(winter)):
        got.append(row(loc.localize(os.path.join(winter, name)), True))
        final += [row(a, False) for a in loc.take_final_path()]
    final += [row(a, False) for a in loc.finish()]
    assert len(got) == 1788
    assert got == want
    assert final == want_final
    right = sum(1 for r in got if r.split(",")[3] == "real" and abs(int(r.split(",")[2]) - int(r.split(",")[0])) <= 1)
    assert right > 1600  # the drive is localized (0.975 within one frame at the default)
