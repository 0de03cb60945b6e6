"""Quick start: run the paper scenario from Python and plot y and y_d.

    python examples/python/quickstart.py [out.png]

Needs the `amca` package (pip install ./crates/python) and matplotlib.
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import amca  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("quickstart.png")

run = amca.run(ROOT / "scenarios" / "paper.toml")
s = run.summary
print(f"{run}: final |e| = {s['final_abs_error']} px, max |u| = {s['max_abs_volts']} V")

t = run["t"]
fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
for i, ax in zip((1, 2), axes):
    ax.plot(t, run[f"y{i}"], label=f"$y_{i}$ (received frame)", lw=1.5)
    ax.plot(t, run[f"yd{i}"], "--", label=f"$y_{{d{i}}}$ (desired)", lw=1.2)
    ax.set_ylabel(f"$y_{i}$ (px)")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
axes[2].plot(t, run["e1"], label="$e_1 = y_1 - y_{d1}$", lw=1)
axes[2].plot(t, run["e2"], label="$e_2 = y_2 - y_{d2}$", lw=1)
axes[2].set_ylabel("e (px)")
axes[2].set_xlabel("t (s)")
axes[2].legend(loc="best")
axes[2].grid(alpha=0.3)
fig.suptitle("AMCA, paper scenario: image feature y and desired path $y_d$")
fig.savefig(out, dpi=120)
print(f"wrote {out}")
