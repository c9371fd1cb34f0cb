"""seqloc: life-long visual place recognition on multi-sequence maps.

The C++ engine (the graph search over multi-sequence maps of the seqloc project) from Python:

    import numpy as np, seqloc
    config = seqloc.load_config("configs/default.yaml")          # or seqloc.Config()
    m = seqloc.Map.build(config, {"summer": "data/summer"})       # image folders, lists, videos
    m = seqloc.Map.from_arrays({"day": codes})                    # uint8 packed codes / float32 rows
    m.save("maps/town"); m = seqloc.Map.load("maps/town")
    loc = seqloc.Localizer(m, config)
    for image in images:                                          # paths, arrays or descriptors
        a = loc.localize(image)                                   # a.sequence, a.frame, a.state ...
    metrics = seqloc.evaluate(m, "data/winter", config, gt="align:1")
    rows = seqloc.read_results("results.csv")

Errors are seqloc.Error (a RuntimeError) with the message the command line prints.
"""
import json as _json
import os as _os

import numpy as _np

from ._seqloc import (  # noqa: F401
    Answer,
    Config,
    DescriptorSettings,
    Drive,
    Error,
    Localizer,
    Map,
    SearchSettings,
    __version__,
    load_config,
)
from . import _seqloc

__all__ = ["Answer", "Config", "DescriptorSettings", "Drive", "Error", "Localizer", "Map",
           "SearchSettings", "evaluate", "evaluation_methods", "load_config", "read_results",
           "__version__"]


_engine_build = Map.build  # the module's own Map.build (replaced below by _build)
Error.__module__ = "seqloc"


def _pairs(items):
    """A dict {name: value} or a list of (name, value, ...) tuples as a list of tuples."""
    if isinstance(items, dict):
        return list(items.items())
    return list(items)


def _build(config, drives, correspondences="positions", skip_unreadable=False):
    """Build a map by describing drives on disk.

    config: a Config (its descriptor settings describe the images).
    drives: {name: path}, a list of (name, path) tuples, or seqloc.Drive objects (with
        condition, poses CSV, video_step). A path is an image folder, a text list of image
        paths, a video file, or a .npy of descriptors (all .npy: a map of external descriptors).
    correspondences: "positions" (pose CSVs or @utm names, within
        config.correspondence_radius_m), "index" (frame k is frame k in every drive) or "none".
    """
    ds = []
    for d in _pairs(drives) if not isinstance(drives, Drive) else [drives]:
        if isinstance(d, Drive):
            ds.append(d)
        else:
            ds.append(Drive(str(d[0]), _os.fspath(d[1])))
    return _engine_build(config, ds, correspondences, skip_unreadable)


def _from_arrays(sequences, positions=None, bits=0, correspondences="positions", radius=25.0,
                 conditions=None):
    """Build a map in memory from descriptor arrays (one per sequence).

    sequences: {name: array} or a list of (name, array). Binary codes as uint8 [N, 8 *
        ceil(bits / 64)] (bit k in byte k/8, bit k%8, least significant first: numpy.packbits(
        ..., bitorder='little') padded to whole 64-bit words), floats as float32 [N, D].
        C-contiguous arrays are used in place (no copy) and kept alive by the map.
    positions: {name: [N, 2] array of x, y metres} (optional; NaN = unknown).
    bits: code length when not 8 * bytes a row.
    """
    positions = positions or {}
    conditions = conditions or {}
    seqs = []
    for name, rows in _pairs(sequences):
        a = _np.asarray(rows)
        if not a.flags.c_contiguous:
            a = _np.ascontiguousarray(a)
        p = positions.get(name)
        seqs.append((str(name), conditions.get(name, ""), a,
                     None if p is None else _np.asarray(p, dtype=_np.float64)))
    return _seqloc.Map._from_arrays(seqs, bits, correspondences, radius)


Map.build = staticmethod(_build)
Map.from_arrays = staticmethod(_from_arrays)


def evaluate(map, queries, config=None, gt="align:1", methods=("graph",), gt_sequence="",
             gt_radius=25.0, gt_places=False, sweep=True, sweep_points=15):
    """Run the evaluation harness (`seqloc eval`'s methods on descriptors) on one drive.

    queries: an image folder / list / .npy path (described with config.descriptor), or a
        descriptor array (uint8 codes or float32 rows, as for Map.from_arrays).
    gt: the ground truth as `seqloc eval --gt` takes it: "align:T", a matching-set CSV, a pose
        CSV (with gt_radius), or "names" (@utm image names); gt_sequence names the map
        sequence of alignments / CSV indices (default the first); gt_places widens to places.
    methods: names of the harness's registry (evaluation_methods()) that need descriptors
        alone: "graph", "exact", "fi", "ablem", "seqslam"; an unknown name is a seqloc.Error
        listing the registered ones.
    sweep: graph / exact accuracy over m (one run per m, as `seqloc eval`; False = --no-sweep).
    Returns report.json's content as a dict: {"methods": {name: metrics}, ...}.
    """
    if config is None:
        config = Config()
    if not isinstance(queries, _np.ndarray):
        queries = _os.fspath(queries)
    text = _seqloc._evaluate(map, queries, config, gt, gt_sequence, float(gt_radius),
                             bool(gt_places), list(methods), bool(sweep), int(sweep_points))
    return _json.loads(text)


def evaluation_methods():
    """The registry of the harness's methods (`seqloc eval --list-methods`), in report order.

    Returns {name: {"description": str, "needs": [str, ...]}}; needs lists "descriptors",
    "images", "fabmap_model", "fabmap_colour_model" (evaluate runs the methods needing
    descriptors alone).
    """
    return {name: {"description": d, "needs": list(needs)} for name, d, needs in _seqloc._methods()}


def read_results(path):
    """Read a results CSV (`seqloc localize --out`, or its .final.csv).

    Returns a dict of columns: query, frame (-1 when hidden), cost, confidence (NaN when
    empty) as NumPy arrays; real, failed as bool arrays; sequence, state as lists of str.
    """
    return _seqloc._read_results(_os.fspath(path))
