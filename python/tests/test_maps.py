import numpy as np
import pytest

import seqloc
from conftest import CONFIG, noisy, route


def test_binary_rows_are_used_in_place_and_kept_alive():
    codes = route(200, 1)
    m = seqloc.Map.from_arrays({"day": codes})
    assert m.sequence_names == ["day"] and m.sequence_sizes == [200] and len(m) == 200
    assert m.descriptor_kind == "binary" and m.descriptor_dims == 256 and m.external_descriptors
    view = m.descriptors(0)
    assert np.shares_memory(view, codes)
    assert not view.flags.writeable
    del codes  # the map keeps the array alive
    assert view.sum() > 0 and np.array_equal(view, route(200, 1))


def test_float_rows_non_contiguous_input_is_copied():
    f = np.random.default_rng(2).random((100, 64)).astype(np.float32)
    m = seqloc.Map.from_arrays([("a", f[:, ::2])])
    assert m.descriptor_kind == "float" and m.descriptor_dims == 32
    assert np.array_equal(m.descriptors(0), f[:, ::2])
    assert not np.shares_memory(m.descriptors(0), f)


def test_bad_arrays_are_errors_naming_the_sequence():
    with pytest.raises(seqloc.Error, match=r"sequence 'a': expected uint8 rows \(binary codes\) or float32 rows, got float64"):
        seqloc.Map.from_arrays({"a": np.zeros((5, 8))})
    with pytest.raises(seqloc.Error, match="sequence 'a': expected a 2-D array"):
        seqloc.Map.from_arrays({"a": np.zeros(8, dtype=np.float32)})
    with pytest.raises(seqloc.Error, match="need 8 \\* ceil\\(bits / 64\\) bytes a row, got 20"):
        seqloc.Map.from_arrays({"a": np.zeros((5, 20), dtype=np.uint8)})
    bad = np.ones((4, 8), dtype=np.float32)
    bad[2, 5] = np.nan
    with pytest.raises(seqloc.Error, match="sequence 'a': row 2, value 5 is NaN or infinite"):
        seqloc.Map.from_arrays({"a": bad})
    codes = np.zeros((3, 8), dtype=np.uint8)
    codes[1, 7] = 0x80  # bit 63 of a 60-bit code
    with pytest.raises(seqloc.Error, match="row 1 has bits set past bit 60"):
        seqloc.Map.from_arrays({"a": codes}, bits=60)
    with pytest.raises(seqloc.Error, match="sequence 'b': descriptors of another kind or size"):
        seqloc.Map.from_arrays([("a", route(5, 1)), ("b", np.zeros((5, 8), dtype=np.uint8))])


def test_positions_give_correspondences_and_answer_positions(tmp_path):
    day, dusk = route(150, 3), noisy(route(150, 3), 30, 4)
    xy = np.stack([np.arange(150) * 2.0, np.zeros(150)], axis=1)
    m = seqloc.Map.from_arrays({"day": day, "dusk": dusk}, positions={"day": xy, "dusk": xy + 0.5})
    assert m.correspondence_count >= 140
    assert m.position(1, 10) == (20.5, 0.5)
    loc = seqloc.Localizer(m)
    answers = [loc.localize(q) for q in noisy(day, 50, 5)]
    right = [a for a in answers if a.matched and abs(a.frame - a.query) <= 1]
    assert len(right) > 135
    for a in right:
        assert a.position == m.position(m.sequence_names.index(a.sequence), a.frame)


def test_save_and_load_round_trip(tmp_path):
    codes = route(120, 6)
    m = seqloc.Map.from_arrays({"day": codes})
    m.save(str(tmp_path / "m"))
    with pytest.raises(seqloc.Error, match="exists"):
        m.save(str(tmp_path / "m"))
    m.save(str(tmp_path / "m"), replace=True)
    back = seqloc.Map.load(str(tmp_path / "m"))
    assert back.sequence_names == ["day"]
    assert np.array_equal(back.descriptors(0), codes)
    # numpy reads the saved descriptors (the documented .npy layout).
    assert np.array_equal(np.load(tmp_path / "m" / "day.descriptors.npy"), codes)
    with pytest.raises(seqloc.Error, match=str(tmp_path / "none")):
        seqloc.Map.load(str(tmp_path / "none"))


def test_build_from_npy_drives_as_the_cli_does(tmp_path, cli):
    codes = route(80, 7)
    np.save(tmp_path / "day.npy", codes)
    m = seqloc.Map.build(seqloc.load_config(CONFIG), {"day": tmp_path / "day.npy"})
    cli("build-map", "--config", CONFIG, "--external", "--drive", f"day={tmp_path / 'day.npy'}", "--out", tmp_path / "cli")
    c = seqloc.Map.load(str(tmp_path / "cli"))
    assert m.descriptor_summary == c.descriptor_summary
    assert np.array_equal(m.descriptors(0), c.descriptors(0))
