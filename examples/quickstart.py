"""Run the benchmark scene, look at the tables, and save a plot.

    python examples/quickstart.py            # writes iso-bench.png and iso-bench.parquet
"""

import matplotlib

matplotlib.use("Agg")

import polars as pl  # noqa: E402
import stochpore  # noqa: E402

scene = stochpore.Scene.builtin("iso-bench").replace(output={"sample_paths": 5})
res = stochpore.run(scene, paths=20_000, seed=1)
print(res)
print(res.plan["material"], res.plan["stability"])

# Mean and spread of the pore radius (m) every 0.3 ns.
a = res.moments.filter(pl.col("variable") == "a")
print(a.filter(pl.col("t").is_in(a["t"].gather_every(10).implode())).select(
    "t", "n", "mean", "std", "q05", "q50", "q95"))

# Fraction of pores collapsed by 1 ns, with its standard error.
print(res.events.filter(pl.col("t") >= 1e-9).head(1))

ax = res.plot("a")
ax.figure.savefig("iso-bench.png", dpi=120, bbox_inches="tight")
print("wrote", res.write("iso-bench.parquet"))
