"""The density of the quasi-static pore radius: Fokker-Planck solution against the
engine's histograms, at several times. Writes fokker_planck.png beside this file.

    python examples/fokker_planck.py

The scene: Y = 0, inertia = false (the quasi-static SDE in a), a 1 um pore in a
2 um shell under 0.2 GPa with uniform noise sigma0 = 2e3 Pa s^0.5; a path is
collapsed (absorbed) at a = 0.3 a0. The Fokker-Planck density integrates to the
probability still open; the rest is the collapsed fraction, shown per panel.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
import stochpore  # noqa: E402
from stochpore.baselines import fokker_planck as fp  # noqa: E402

times = [0.0, 2e-10, 4e-10, 6e-10, 8e-10, 1e-9]  # s
lo, hi, bins = 0.31e-6, 1.35e-6, 52  # histogram of a (m)
d = stochpore.Scene.builtin("iso-bench").to_dict()
d["material"] = {"Y": 0.0, "eta": 0.1, "rho": 1900.0}
d["loading"] = {"kind": "step", "P": 2e8}
d["physics"]["inertia"] = False
d["noise"] = {"kind": "constant", "sigma0": 2e3, "spatial": "uniform"}
d["solver"] = {"method": "euler", "dt": 1e-12}
d["output"] = {"t_end": times[-1], "times": times, "variables": ["a"], "collapse": 0.3,
               "histogram_bins": bins, "histogram_range": {"a": [lo, hi]}, "quantiles": [0.5]}
scene = stochpore.Scene.from_dict(d)

paths = 40_000
res = stochpore.run(scene, paths=paths, seed=1)
model = fp.QuasiStaticPore.from_scene(scene)
sol = fp.solve(model, times, cells=800, steps=4000)
avg = sol.bin_averages(lo, hi, bins)
width = (hi - lo) / bins

fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
for k, (ax, t) in enumerate(zip(axes.flat, times, strict=True)):
    h = res.histograms.filter((pl.col("t") == t) & pl.col("bin_lo").is_finite()
                              & pl.col("bin_hi").is_finite()).sort("bin_lo")
    mid = 0.5 * (h["bin_lo"] + h["bin_hi"]).to_numpy() * 1e6
    if k == 0:
        ax.axvline(model.a0 * 1e6, color="C1", lw=2, label="point mass at a0")
    else:
        ax.errorbar(mid, h["density"].to_numpy() * 1e-6, yerr=h["sem"].to_numpy() * 1e-6,
                    fmt="o", ms=2.5, color="0.3", lw=0.8, label=f"engine, {paths} paths")
        ax.plot(sol.centres * 1e6, sol.density[k] * 1e-6, color="C1", lw=1.8,
                label="Fokker-Planck")
        l1 = np.abs(h["density"].to_numpy() - avg[k]).sum() * width
        # The peak drifts left with time: the note goes on the emptier side.
        x, ha = (0.03, "left") if k < 3 else (0.97, "right")
        ax.text(x, 0.95, f"collapsed: MC {res.events['fraction'][k]:.3f}, "
                f"FP {sol.collapsed[k]:.3f}\nL1 = {l1:.3f}", transform=ax.transAxes,
                va="top", ha=ha, fontsize=8)
    ax.set_title(f"t = {t * 1e9:.1f} ns", fontsize=10)
    ax.set_xlim(lo * 1e6, hi * 1e6)
for ax in axes[1]:
    ax.set_xlabel("a (um)")
for ax in axes[:, 0]:
    ax.set_ylabel("density (1/um)")
handles = axes.flat[0].get_legend_handles_labels()[0] + \
    axes.flat[1].get_legend_handles_labels()[0]
axes.flat[0].legend(handles=handles, fontsize=8, loc="upper left")
fig.suptitle("Quasi-static pore radius: density p(a, t), absorbing at a = 0.3 a0")
fig.tight_layout()
out = Path(__file__).with_name("fokker_planck.png")
fig.savefig(out, dpi=110)
print("wrote", out)
