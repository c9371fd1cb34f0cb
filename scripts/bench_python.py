#!/usr/bin/python3
"""Per-call overhead of the Python Localizer over the C++ call (issue 12's target: <= 2 us).

One 256-bit code a call against a 10k-frame map of random codes; the query stream is a drive
of that map (each code with 40 of 256 bits flipped). The same calls are timed in a C++ loop
(seqloc._seqloc._time_cpp_codes: the public C++ API) and in a Python loop (Localizer.localize
and Localizer.localize_code), each on a fresh Localizer, back to back in each of --rounds
paired rounds; the overhead is the median over rounds of the difference. Prints the machine,
the table and PASS / MISS; --json PATH writes the numbers.

    PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python.py [--frames 10000] [--queries 5000] [--rounds 15]
"""
import argparse
import json
import os
import platform
import time

import numpy as np

import seqloc


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=10000)
    p.add_argument("--queries", type=int, default=5000)
    p.add_argument("--rounds", type=int, default=15)
    p.add_argument("--target-us", type=float, default=2.0)
    p.add_argument("--json")
    a = p.parse_args()

    rng = np.random.default_rng(1)
    codes = rng.integers(0, 256, size=(a.frames, 32), dtype=np.uint8)
    frames = np.arange(a.queries) % a.frames
    bits = np.unpackbits(codes[frames], axis=1, bitorder="little")
    for r in range(len(bits)):
        bits[r, rng.integers(0, 256, size=40)] ^= 1
    drive = np.packbits(bits, axis=1, bitorder="little")
    rows = list(drive)  # one 1-D uint8 array a query, made before timing
    m = seqloc.Map.from_arrays({"day": codes})

    # Paired rounds: in each, the C++ loop and each Python loop run the same stream on fresh
    # Localizers back to back, so a slow spell of the shared machine hits both; the overhead is
    # the median over rounds of (Python - C++), the per-call times the best rounds.
    names = ("localize", "localize_code")
    best = {"cpp": float("inf"), "localize": float("inf"), "localize_code": float("inf")}
    diffs = {n: [] for n in names}
    for _ in range(a.rounds):
        loc = seqloc.Localizer(m)
        s, _ = seqloc._seqloc._time_cpp_codes(loc, drive)
        cpp_round = s / a.queries
        best["cpp"] = min(best["cpp"], cpp_round)
        for name in names:
            loc = seqloc.Localizer(m)
            f = getattr(loc, name)
            t0 = time.perf_counter()
            for q in rows:
                f(q)
            t = (time.perf_counter() - t0) / a.queries
            best[name] = min(best[name], t)
            diffs[name].append(t - cpp_round)

    print(f"machine: {platform.node()}, {os.cpu_count()} threads, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, seqloc {seqloc.__version__}")
    print(f"map {a.frames} frames of 256-bit codes, {a.queries} queries a round, {a.rounds} paired rounds "
          f"(us/call: best round; over C++: median of the rounds' differences)")
    print(f"{'call':<32}{'us/call':>10}{'over C++ us':>14}{'ratio':>8}  target")
    cpp = best["cpp"] * 1e6
    print(f"{'C++ Localizer::localize_code':<32}{cpp:>10.3f}{'':>14}{1.0:>8.2f}")
    out = {"frames": a.frames, "queries": a.queries, "rounds": a.rounds, "cpp_us": cpp, "python": {}}
    ok = True
    for name in ("localize", "localize_code"):
        us = best[name] * 1e6
        over = float(np.median(diffs[name])) * 1e6
        verdict = "PASS" if over <= a.target_us else "MISS"
        ok = ok and verdict == "PASS"
        print(f"{'Python Localizer.' + name:<32}{us:>10.3f}{over:>14.3f}{us / cpp:>8.2f}  <= {a.target_us} us over: {verdict}")
        out["python"][name] = {"us": us, "over_cpp_us": over, "ratio": us / cpp, "verdict": verdict}
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
