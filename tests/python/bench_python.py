"""Timings of the Python bindings for docs/performance.md (not a test: no assertions).

    target/python-venv/bin/python tests/python/bench_python.py

1. amca.run of the paper scenario against the Rust in-memory run of the same loaded
   scenario (scenario::run into sim::Series, timed inside Rust), interleaved so that both see
   the same machine load; medians and their ratio.
2. One Controller.step call from Python (numpy arrays and tuples as inputs), median of
   batches of 1 000 calls.
"""

import pathlib
import statistics
import time

import numpy as np

import amca
from amca import _amca

ROOT = pathlib.Path(__file__).resolve().parents[2]
text = (ROOT / "scenarios" / "paper.toml").read_text()

rust, py = [], []
for _ in range(30):
    rust.append(_amca._rust_run_seconds(text, None, 1)[0])
    t = time.perf_counter()
    amca.run(text)
    py.append(time.perf_counter() - t)
mr, mp = statistics.median(rust), statistics.median(py)
print(f"paper run: Rust in-memory {mr * 1e3:.2f} ms, amca.run {mp * 1e3:.2f} ms, ratio {mp / mr:.3f}")

if hasattr(amca, "Controller"):
    ctl = amca.Controller(text)
    plant = amca.Plant(text)
    q, qd = plant.q0, plant.qd0
    y = plant.camera(q)
    tq, tqd, ty = tuple(q), tuple(qd), tuple(y)
    for label, args in (("numpy inputs", (q, qd, y)), ("tuple inputs", (tq, tqd, ty))):
        batches = []
        for b in range(30):
            ctl.reset()
            t0 = time.perf_counter()
            for k in range(1000):
                ctl.step(k * 1e-3, args[0], args[1], args[2], 0.0)
            batches.append((time.perf_counter() - t0) / 1000)
        print(f"Controller.step ({label}): median {statistics.median(batches) * 1e6:.2f} us per call")
    s = ctl.step(0.0, q, qd, y, 0.0)
    t0 = time.perf_counter()
    for _ in range(1000):
        s.volts
    print(f"Step.volts (a new 2-element array): {(time.perf_counter() - t0) * 1e3:.2f} us per access")
