# %% [markdown]
# # The paper's two-arm comparison, from Python
#
# Two 3-link planar arms reach a formation over a network: cooperative IDA-PBC (Thm 1, scenario
# s1) against cooperative r-PBC with the scattering transformation (Thm 4, scenario s2), then
# both under constant delays of 0.1 to 1 s. Every run is coop's engine (`coop sim`), called from
# Python with the GIL released, so the runs of a cell go in parallel on the cores.
#
#     .venv/bin/python examples/python/two_arm_comparison.py --out out/two-arms
#
# Cells are marked `# %%`: the script opens as a notebook in VS Code or Jupytext.

# %%
import argparse
import concurrent.futures as cf
import copy
import pathlib
import tomllib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import coop

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--out", default="two-arm-comparison", help="folder for the figures")
args = parser.parse_args()
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## s1 and s2, side by side (two threads)

# %%
files = {
    "IDA-PBC (s1)": SCENARIOS / "paper-s1-ida-two-arms.toml",
    "r-PBC (s2)": SCENARIOS / "paper-s2-rpbc-two-arms.toml",
}
with cf.ThreadPoolExecutor(max_workers=2) as pool:
    runs = dict(zip(files, pool.map(coop.simulate, files.values())))


def crossing(t, err, level):
    below = np.nonzero(err < level)[0]
    # The time after which the error stays below `level` (None: never).
    if len(below) == 0 or below[-1] != len(err) - 1:
        return None
    gaps = np.nonzero(np.diff(below) != 1)[0]
    first = below[gaps[-1] + 1] if len(gaps) else below[0]
    return float(t[first])


def secs(t):
    return "never" if t is None else f"{t:.3f} s"


for label, run in runs.items():
    e = run.edges[0]
    s = run.summary["edges"][0]
    print(
        f"{label}: below 1 cm at {secs(s['t_below_1cm_s'])}, below 1 mm at "
        f"{secs(s['t_below_1mm_s'])}, final error {s['error_final_m']:.4g} m "
        f"(from the arrays: 1 cm at {secs(crossing(e['t'], e['error_m'], 1e-2))})"
    )

# %% [markdown]
# ## Figures: paths, consensus error, end-effector coordinates, energy

# %%
fig, axes = plt.subplots(2, 2, figsize=(13, 10))
for col, (label, run) in enumerate(runs.items()):
    ax = axes[0, 0]
    for i, (name, a) in enumerate(run.agents.items()):
        ax.plot(a["z"][:, 0], a["z"][:, 1], color=f"C{2 * col + i}", label=f"{label} {name}")
    e = run.edges[0]
    axes[0, 1].semilogy(e["t"], e["error_m"], label=label)
    a = run.agents["arm_a"]
    axes[1, 0].plot(a["t"], a["z"][:, 0], label=f"{label} arm_a x")
    axes[1, 0].plot(a["t"], a["z"][:, 1], "--", label=f"{label} arm_a y")
    total = sum(x["storage_j"] for x in run.agents.values())
    axes[1, 1].plot(a["t"], total, label=f"{label} closed-loop storage")
    if run.summary["method"] == "r-pbc":
        axes[1, 1].plot(e["t"], e["channel_energy_j"], label=f"{label} channel energy")
axes[0, 0].set(title="end-effector paths", xlabel="x (m)", ylabel="y (m)", aspect="equal")
axes[0, 1].set(title="consensus error", xlabel="t (s)", ylabel="|z_a - z_b + z*| (m)")
axes[1, 0].set(title="end-effector coordinates", xlabel="t (s)", ylabel="m")
axes[1, 1].set(title="energy", xlabel="t (s)", ylabel="J")
for ax in axes.flat:
    ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(out / "s1-s2.png", dpi=100)

# %% [markdown]
# ## Both methods under a constant delay
#
# The delay scenarios s3 with their random walk replaced by a constant delay per link, from a
# dict: each run is the file with one value changed, checked by coop's loader.

# %%
bases = {}
for method, file in [("ida-pbc", "paper-s3-delay-ida.toml"), ("r-pbc", "paper-s3-delay-rpbc.toml")]:
    with open(SCENARIOS / file, "rb") as f:
        bases[method] = tomllib.load(f)
delays = [0.1, 0.3, 0.5, 1.0]


def with_delay(method, delay):
    d = copy.deepcopy(bases[method])
    d["network"]["link"]["delay"] = {"kind": "constant", "delay_s": delay}
    d["name"] = f"{method}-delay-{delay}"
    return d


jobs = [(m, t) for m in bases for t in delays]
with cf.ThreadPoolExecutor() as pool:
    results = list(pool.map(lambda j: coop.simulate(with_delay(*j)), jobs))

fig, ax = plt.subplots(figsize=(8, 5))
for method in bases:
    final = [r.summary["edges"][0]["error_final_m"] for (m, _), r in zip(jobs, results) if m == method]
    ax.semilogy(delays, final, "o-", label=method)
    for t, err in zip(delays, final):
        print(f"{method}, constant delay {t} s: final error {err:.4g} m")
ax.set(xlabel="constant delay (s)", ylabel="final consensus error at 10 s (m)")
ax.legend()
fig.tight_layout()
fig.savefig(out / "delay.png", dpi=100)
print(f"figures in {out}")
