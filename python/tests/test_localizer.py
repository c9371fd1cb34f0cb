import numpy as np
import pytest

import seqloc
from conftest import SOURCE, noisy, route


@pytest.fixture
def day_map():
    return seqloc.Map.from_arrays({"day": route(300, 11)})


def test_answers_locate_a_noisy_drive_and_report_every_field(day_map):
    loc = seqloc.Localizer(day_map)
    drive = noisy(route(300, 11), 60, 12)
    answers = [loc.localize(q) for q in drive]
    assert [a.query for a in answers] == list(range(300))
    right = sum(a.matched and abs(a.frame - a.query) <= 1 for a in answers)
    assert right > 280
    a = answers[100]
    assert a.state == "real" and a.sequence == "day" and 0 <= a.confidence <= 1
    assert a.evaluations > 0 and a.position is None  # the map has no positions
    final = loc.finish()
    assert [f.query for f in final] == list(range(300))


def test_reset_replays_as_a_fresh_localizer(day_map):
    drive = noisy(route(300, 11), 60, 13)
    fresh = seqloc.Localizer(day_map)
    want = [(a.query, a.state, a.frame, a.cost) for a in map(fresh.localize, drive[:200])]
    loc = seqloc.Localizer(day_map)
    for q in drive[:77]:
        loc.localize_code(q)
    loc.reset()
    assert loc.queries == 0
    got = [(a.query, a.state, a.frame, a.cost) for a in map(loc.localize, drive[:200])]
    assert got == want


def test_python_and_cpp_calls_give_the_same_answers(day_map):
    # The overhead benchmark (scripts/bench_python.py) times this C++ loop against Python calls.
    drive = noisy(route(300, 11), 60, 14)
    a, b = seqloc.Localizer(day_map), seqloc.Localizer(day_map)
    _, matched = seqloc._seqloc._time_cpp_codes(a, drive)
    answers = [b.localize(q) for q in drive]
    assert matched == sum(x.matched for x in answers)
    assert [(x.query, x.frame) for x in a.finish()] == [(x.query, x.frame) for x in b.finish()]


def test_bad_queries_raise_the_cli_messages(day_map):
    loc = seqloc.Localizer(day_map)
    with pytest.raises(seqloc.Error, match=r"^localizer: a query code of 16 bytes; the map's codes are 256 bits \(32 bytes\)$"):
        loc.localize(np.zeros(16, dtype=np.uint8))
    with pytest.raises(seqloc.Error, match="a float vector was given"):
        loc.localize(np.zeros(256, dtype=np.float32))
    with pytest.raises(seqloc.Error, match="expected a uint8 code, a float32 vector or a uint8 image, got float64"):
        loc.localize(np.zeros(256))
    with pytest.raises(seqloc.Error, match="^/nonexistent/q.png: no such file$"):
        loc.localize("/nonexistent/q.png")
    with pytest.raises(seqloc.Error, match="not images"):
        loc.localize(np.zeros((32, 64), dtype=np.uint8))
    assert loc.queries == 0
    f = seqloc.Map.from_arrays({"f": np.ones((20, 8), dtype=np.float32)})
    q = np.ones(8, dtype=np.float32)
    q[3] = np.inf
    with pytest.raises(seqloc.Error, match="query value 3 is NaN or infinite"):
        seqloc.Localizer(f).localize(q)


def test_config_in_code_and_from_yaml():
    c = seqloc.load_config(f"{SOURCE}/configs/constant-speed.yaml")
    assert c.search.speeds == ["1"] and c.search.relocalization_trace == 0
    c = seqloc.load_config(f"{SOURCE}/configs/default.yaml")
    assert c.search.speeds[0] == "1/4" and c.search.relocalization_trace > 0
    c = seqloc.Config()
    assert c.descriptor.method == "ldb" and c.search.non_match_cost == pytest.approx(1.5)
    c.search.max_nodes = 0
    with pytest.raises(seqloc.Error, match="config: localizer: .*max_nodes"):
        c.check()
    with pytest.raises(seqloc.Error, match="/nonexistent.yaml"):
        seqloc.load_config("/nonexistent.yaml")


def write_pgm(path, grey):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (grey.shape[1], grey.shape[0]))
        f.write(np.ascontiguousarray(grey).tobytes())


def test_images_as_arrays_and_files_give_the_same_answers(tmp_path):
    rng = np.random.default_rng(21)
    images = [rng.integers(0, 256, size=(48, 96), dtype=np.uint8) for _ in range(40)]
    for i, im in enumerate(images):
        write_pgm(tmp_path / f"f{i:03d}.pgm", im)
    config = seqloc.load_config(f"{SOURCE}/configs/default.yaml")
    m = seqloc.Map.build(config, {"day": tmp_path})
    assert m.sequence_sizes == [40] and m.descriptor_summary.startswith("ldb 256")
    a, b, c = (seqloc.Localizer(m, config) for _ in range(3))
    for i, im in enumerate(images):
        x = a.localize(im)
        y = b.localize(tmp_path / f"f{i:03d}.pgm")
        z = c.localize(np.stack([im, im, im], axis=2))  # BGR, grey
        assert (x.state, x.frame, x.cost) == (y.state, y.frame, y.cost) == (z.state, z.frame, z.cost)
