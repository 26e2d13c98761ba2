"""Hot spots in a collapsing HMX pore: temperature profiles T(r) over time and
the probability of ignition against time, from the built-in hmx-hotspot scene.

    python examples/hotspot.py        # writes examples/hotspot.png (about 20 s on 2 cores)
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
import stochpore  # noqa: E402

scene = stochpore.Scene.builtin("hmx-hotspot")
res = stochpore.run(scene)
print(res)
print("why:", *res.plan["reasons"], sep="\n  ")
print("energy balance:", res.diagnostics["energy_balance"])

fig, (ax_t, ax_p) = plt.subplots(1, 2, figsize=(12, 4.5))

# Mean T against the distance from the pore surface, at a few output times.
times = res.profile_table["t"].unique().sort().to_numpy()
a_mean = res.moments.filter(pl.col("variable") == "a").sort("t")
for i, t in enumerate(times[2:14:2]):
    prof = res.profiles(float(t))
    a = float(a_mean.filter(pl.col("t") == t)["mean"][0])
    depth = (prof["r_mean"].to_numpy() - a) * 1e6  # um below the surface
    color = plt.cm.inferno(0.15 + 0.12 * i)
    ax_t.plot(depth, prof["T_mean"], color=color, label=f"{t * 1e9:.0f} ns")
    ax_t.fill_between(depth, prof["T_q05"], prof["T_q95"], color=color, alpha=0.15)
tm = res.plan["thermal_material"]["Tm"]
ax_t.axhline(tm, ls=":", color="0.3", lw=1, label="Tm")
ax_t.set_xscale("symlog", linthresh=0.01)
ax_t.set_xlim(0.0, None)
ax_t.set_xlabel("depth below the pore surface r - a (um)")
ax_t.set_ylabel("T (K): mean, 5-95 % band")
ax_t.set_title("temperature profiles")
ax_t.legend(fontsize="small")

# Probability that each event has happened by t, with a 2-sem band.
for name, color in (("ignition", "C3"), ("melting", "C1"), ("collapse", "C0")):
    ev = res.events.filter(pl.col("event") == name).sort("t")
    t = ev["t"].to_numpy() * 1e9
    f, s = ev["fraction"].to_numpy(), ev["sem"].to_numpy()
    ax_p.plot(t, f, color=color, label=name)
    ax_p.fill_between(t, np.clip(f - 2 * s, 0, 1), np.clip(f + 2 * s, 0, 1), color=color,
                      alpha=0.2)
ax_p.set_xlabel("t (ns)")
ax_p.set_ylabel("fraction of paths (± 2 sem)")
ax_p.set_title(f"ignition (T_surface >= {scene.to_dict()['output']['T_ign']:.0f} K)")
ax_p.legend(fontsize="small")

out = Path(__file__).with_name("hotspot.png")
fig.tight_layout()
fig.savefig(out, dpi=110)
print("wrote", out)
