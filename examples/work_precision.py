"""Work-precision on iso-bench at t = 1 ns: every solver, adaptive steps and
Richardson extrapolation against the numpy Euler-Maruyama baseline, on one shared
Brownian sample. Writes examples/work_precision.png and prints the speed-up at a
relative weak error of 1e-3 on the mean and the std of the pore radius.

    python examples/work_precision.py            # about 30 s on 2 cores
    python examples/work_precision.py --paths 1000 --quick
"""

import argparse
from pathlib import Path

import stochpore
from stochpore.work_precision import speedup

p = argparse.ArgumentParser()
p.add_argument("--paths", type=int, default=4000)
p.add_argument("--quick", action="store_true", help="three steps per solver only")
args = p.parse_args()

dts = [3.2e-11, 1.6e-11, 8e-12, 4e-12, 2e-12, 1e-12, 5e-13, 2.5e-13]
if args.quick:
    dts = [3.2e-11, 1.6e-11, 8e-12]
table = stochpore.work_precision(
    "iso-bench", solvers=["euler", "heun", "platen15"], dts=dts, paths=args.paths, t=1e-9,
    reference=("heun", 1.5625e-14 if not args.quick else 1e-12), rtols=[1e-2, 1e-3],
    adaptive=["platen15"], adaptive_dt=4e-12, richardson=["heun", "platen15"],
    plot=Path(__file__).with_name("work_precision.png"))
print(table.select("solver", "dt", "rtol", "steps", "wall_s", "mean_rel", "std_rel"))
s = speedup(table, 1e-3)
if s["best"] is not None:
    print(f"best: {s['best']['solver']} at dt {s['best']['dt']:g} s, {s['best']['wall_s']:.3f} s")
if s["speedup"] is not None:
    print(f"speed-up over numpy at equal weak error 1e-3: {s['speedup']:.1f}x")
