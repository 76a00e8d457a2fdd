"""Fly the paper's four-obstacle experiment from Python and plot it (notebook-style).

    pip install ./crates/python matplotlib
    python crates/python/examples/plot_run.py [OUT.png]
"""

# %% Run the scenario: the summary is a dict, the state a dict of numpy arrays.
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import slung  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[3]
scenario = slung.Scenario.from_path(root / "scenarios" / "paper-exp3.toml")
run = scenario.run()
s = run.state
print(f"{scenario.name}: {run.outcome}, time to target {run.summary['time_to_target_s']:.2f} s")

# %% Top view with the trunks, and the load swing against time.
fig, (top, swing) = plt.subplots(1, 2, figsize=(11, 4))
top.plot(s["x"], s["y"], label="vehicle")
top.plot(s["load_x"], s["load_y"], label="load", alpha=0.7)
top.plot(s["ref_x"], s["ref_y"], "--", label="reference", alpha=0.7)
top.set(xlabel="x [m]", ylabel="y [m]", title="top view", aspect="equal")
top.legend()
swing.plot(s["t"], 180 / 3.141592653589793 * s["swing"])
swing.set(xlabel="t [s]", ylabel="swing [deg]", title="load swing")
fig.tight_layout()
out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("slung-run.png")
fig.savefig(out, dpi=100)
print(f"wrote {out}")
