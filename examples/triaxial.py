"""The classic drained triaxial picture of a dense sand-like material, from the
built-in ``dp-triaxial`` scene: deviator stress q against axial strain (ensemble
mean and the 5-95 % band) and volumetric strain against axial strain (dilatancy).

    python examples/triaxial.py                      # writes examples/triaxial.png
    python examples/triaxial.py --paths 200 --out /tmp/t.png

Tension is positive in the tables: the axial strain is -eps_zz (compression
positive on the plot) and eps_v > 0 is dilation.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402
import stochpore  # noqa: E402


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--paths", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("triaxial.png"))
    a = ap.parse_args(argv)
    scene = stochpore.Scene.builtin("dp-triaxial")
    res = stochpore.run(scene, paths=a.paths, threads=a.threads, progress=False)
    m = res.moments

    def col(var: str, name: str) -> list[float]:
        return m.filter(pl.col("variable") == var).sort("t")[name].to_list()

    axial = [-100 * e for e in col("eps_zz", "mean")]  # % (eps_zz is exact: no spread)
    d = scene.to_dict()
    phi = math.radians(d["yield"]["friction_angle"])
    pc = d["loading"]["confining"]
    # Mohr-Coulomb failure in triaxial compression (the outer cone matches it):
    # q_f = M (p_c + q_f / 3), M = 6 sin(phi) / (3 - sin(phi)).
    big_m = 6 * math.sin(phi) / (3 - math.sin(phi))
    q_f = big_m * pc / (1 - big_m / 3)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    kpa = [q / 1e3 for q in col("q", "mean")]
    ax1.fill_between(axial, [q / 1e3 for q in col("q", "q05")],
                     [q / 1e3 for q in col("q", "q95")], alpha=0.3, color="C0",
                     label="5-95 % of paths")
    ax1.plot(axial, kpa, color="C0", lw=2, label="mean")
    ax1.axhline(q_f / 1e3, color="0.4", ls="--", lw=1, label="Mohr-Coulomb q_f")
    ax1.set_xlabel("axial strain -eps_zz (%)")
    ax1.set_ylabel("deviator stress q (kPa)")
    ax1.set_title(f"p_c = {pc / 1e3:.0f} kPa, phi = {d['yield']['friction_angle']:.0f} deg")
    ax1.legend(loc="lower right", fontsize="small")
    ev = [100 * e for e in col("eps_v", "mean")]
    ax2.fill_between(axial, [100 * e for e in col("eps_v", "q05")],
                     [100 * e for e in col("eps_v", "q95")], alpha=0.3, color="C1",
                     label="5-95 % of paths")
    ax2.plot(axial, ev, color="C1", lw=2, label="mean")
    ax2.axhline(0, color="0.6", lw=0.8)
    ax2.set_xlabel("axial strain -eps_zz (%)")
    ax2.set_ylabel("volumetric strain eps_v (%, dilation > 0)")
    ax2.set_title(f"dilatancy angle {d['flow']['dilatancy_angle']:.0f} deg")
    ax2.legend(loc="upper left", fontsize="small")
    fig.suptitle(f"stochpore dp-triaxial: {res.plan['paths']} paths")
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    plt.close(fig)
    print("wrote", a.out)
    return a.out


if __name__ == "__main__":
    main()
