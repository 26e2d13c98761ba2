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

# Mean and spread of the pore radius every 0.3 ns (the tables are SI: s and m; shown
# here in ns and µm).
a = res.moments.filter(pl.col("variable") == "a")
print(a.filter(pl.col("t").is_in(a["t"].gather_every(10).implode())).select(
    (pl.col("t") * 1e9).alias("t_ns"), "n",
    *[(pl.col(c) * 1e6).alias(f"{c}_um") for c in ("mean", "std", "q05", "q50", "q95")]))

# Fraction of pores collapsed by 1 ns, with its standard error: iso-bench's 51 output
# times are 0.03 ns apart, so take the one nearest 1 ns (0.99 ns) and say which it is.
collapse = res.events.filter(pl.col("event") == "collapse")
row = collapse.row(int((collapse["t"] - 1e-9).abs().arg_min()), named=True)
print(f"collapsed by t = {row['t'] * 1e9:.2f} ns: {row['fraction']:.4f} "
      f"(sem {row['sem']:.4f}, {row['count']} of {row['n']} paths)")

ax = res.plot("a")
ax.figure.savefig("iso-bench.png", dpi=120, bbox_inches="tight")
print("wrote", res.write("iso-bench.parquet"))
