"""Results of a run: polars tables of moments, events and sampled paths."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

if TYPE_CHECKING:
    from matplotlib.axes import Axes

# Units of the output variables, for labels.
UNITS = {
    "a": "m", "v": "m/s", "alpha": "-", "b": "m", "porosity": "-", "P": "Pa",
    "T_surface": "K", "T_max": "K", "hotspot_radius": "m", "heat": "J", "kinetic": "J",
    "work": "J", "noise_work": "J", "balance": "J",
    # flow model (strains are dimensionless)
    "p": "Pa", "q": "Pa", "f": "Pa", "W_p": "Pa", "lambda": "1/s", "angle": "rad",
    **{f"sigma_{c}": "Pa" for c in ("xx", "yy", "zz", "yz", "xz", "xy")},
}

# The physical domain of the variables that have one: a plotted band is clipped to
# it (a mean - std below a = 0 is no radius a path can have).
DOMAIN: dict[str, tuple[float, float]] = {
    "a": (0.0, math.inf), "b": (0.0, math.inf), "alpha": (1.0, math.inf),
    "porosity": (0.0, 1.0), "T_surface": (0.0, math.inf), "T_max": (0.0, math.inf),
    "hotspot_radius": (0.0, math.inf), "heat": (0.0, math.inf), "kinetic": (0.0, math.inf),
    "steps": (0.0, math.inf), "rejected": (0.0, math.inf),
    # flow model
    "q": (0.0, math.inf), "lambda": (0.0, math.inf), "kappa": (0.0, math.inf),
    "eps_p_eq": (0.0, math.inf), "angle": (0.0, math.pi),
}

# SI prefixes for axis labels; only units that read well with one get scaled.
_PREFIXES = {-15: "f", -12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G",
             12: "T"}
_SCALED = {"m", "s", "Pa", "J"}


def unit_scale(unit: str, values: Any, largest: int = 12) -> tuple[float, str]:
    """(factor, label) that shows ``values`` (in ``unit``) as numbers from 1 to 1000
    with an SI prefix: 2e-6 m -> (1e6, "µm"). Units without a natural prefix (K,
    m/s, -) are left as they are; ``largest`` caps the prefix (3 for time: no ks)."""
    if unit not in _SCALED:
        return 1.0, unit
    x = np.asarray(values, dtype=float)
    x = np.abs(x[np.isfinite(x)])
    top = float(x.max()) if x.size else 0.0
    if top == 0.0:
        return 1.0, unit
    k = int(math.floor(math.log10(top) / 3)) * 3
    k = max(min(k, largest), min(_PREFIXES))
    return 10.0 ** -k, f"{_PREFIXES[k]}{unit}"


def _nan_to_null(frame: pl.DataFrame) -> pl.DataFrame:
    """Empty cells (n = 0, an event no path reached, a statistic that needs spread)
    as null, as polars users expect, rather than NaN."""
    floats = [c for c, t in frame.schema.items() if t in (pl.Float64, pl.Float32)]
    if not floats or frame.height == 0:
        return frame
    return frame.with_columns(pl.col(floats).fill_nan(None))


def json_columns(frame: pl.DataFrame) -> dict[str, list[Any]]:
    """A table as JSON columns: JSON has no NaN, so empty cells are null."""
    return _nan_to_null(frame).to_dict(as_series=False)


def _frame(columns: dict[str, Any], schema: dict[str, Any]) -> pl.DataFrame:
    if not columns or len(next(iter(columns.values()))) == 0:
        return pl.DataFrame(schema=schema)
    return pl.DataFrame(columns)


class Result:
    """The statistics of one ensemble run.

    Attributes
    ----------
    moments : polars.DataFrame
        One row per (t, variable): ``t`` (s), ``variable``, ``n`` (paths in the
        statistic), ``mean``, ``std`` (sample, n - 1; 0 for a single path), ``sem``
        (std/sqrt(n)),
        ``skew`` (g1), ``kurt`` (excess, g2), ``min``, ``max``, and one column per
        requested quantile named ``q`` + percent: q05, q50, q95, q02.5, q99.9.
        Values are in the variable's SI unit. Undefined statistics (no path in the
        cell, or no spread for skew and kurt) are null.
    events : polars.DataFrame
        One row per (t, event): ``count`` and ``fraction`` of the ``n`` paths that
        reached the event by t, and the binomial standard error ``sem``; then the
        hitting time (s) among the paths that reached it by t: ``t_hit_mean``,
        ``t_hit_std``, ``t_hit_sem`` and the quantile columns ``t_hit_q05``, ...
        (null while no path has). Events: ``collapse`` (a <= collapse * a0), and for
        thermal scenes ``melting`` (T_surface >= Tm) and ``ignition`` (T_surface >=
        ``output.T_ign``, when given).
    paths : polars.DataFrame
        Long table ``path, t, variable, value`` of the first ``sample_paths`` paths.
    histograms : polars.DataFrame
        With ``[output] histogram_bins > 0``: per (t, variable) one row per bin with
        ``bin_lo, bin_hi`` (the variable's unit), ``count``, ``density`` (count/(n
        width), 1/unit) and its binomial ``sem``; plus a row below the range
        (bin_lo = -inf) and one above (bin_hi = inf) whose density is null.
    work : polars.DataFrame
        Flow scenes with ``[output] work_windows``: per window and output time t >= w,
        ``t``, ``window`` (s), ``n``, ``p_neg`` (the fraction of paths whose plastic
        work over the window is negative) and ``p_neg_sem``, the fluctuation-theorem
        slope ln[p(W)/p(-W)]/W (1/Pa) fitted on mirror histogram bins (``ft_slope``,
        ``ft_slope_sem``, ``ft_pairs``) and from the Gaussian moments
        (``ft_slope_gauss``, ``ft_slope_gauss_sem``), and ``mean``/``std`` of the work
        over the window (Pa). Empty otherwise.
    plan : dict
        What ran: variant (and ``reasons``: why), solver, steps, paths, seed,
        memory, stability limits.
    profile_table : polars.DataFrame
        Thermal scenes with ``output.profiles = true``: per (t, shell) the shell's
        Lagrangian coordinate ``m`` (m^3, solid volume inside it over 4 pi / 3) and
        initial radius ``R0`` (m), then ``T_`` + statistic (K) and ``r_`` +
        statistic (m, its current radius) for n, mean, std, sem, ... and quantiles.
        ``profiles(t)`` selects one output time.
    stop : dict
        How the run ended: ``paths`` simulated and ``target_met`` (True/False with
        ``[ensemble.target_sem]``, else None).
    target : polars.DataFrame
        With a target: per checked (t, variable) ``n``, ``mean``, ``sem``, ``limit``
        (the bound on sem) and ``met`` (bool), at the stop. Empty otherwise.
    levels : polars.DataFrame
        ``[ensemble] estimator = "mlmc"``: per level and target cell (then per event
        and output time) ``level``, ``dt`` (s), ``n`` (samples), ``cost`` (model steps
        per sample, fine and coarse), ``t`` (s), ``variable``, and ``mean_p``,
        ``var_p``, ``mean_y``, ``var_y``: mean and variance of P_l and of the
        correction Y_l = P_l - P_{l-1} (Y_0 = P_0) in the variable's unit, ``kurt_y``
        (the kurtosis of Y_l) and ``consistency`` (Giles's check |E P_l - E P_{l-1} -
        E Y_l| over 3 standard errors; above 1 the levels disagree). Empty for
        plain Monte Carlo. Under MLMC ``moments`` holds ``n`` (level-0 samples),
        ``mean``, ``std`` and their MLMC standard errors ``sem`` and ``std_sem``;
        ``events`` the fractions with their MLMC ``sem``. Quantiles, histograms and
        sampled paths are not MLMC quantities and are omitted (the plan's ``mlmc``
        entry says so).
    mlmc : polars.DataFrame
        MLMC runs: per target quantity (then per event's fraction at the last output)
        ``quantity``, ``moment``, ``estimate``, ``se``, ``bias`` (estimated from the
        finest levels), ``eps`` (the RMSE bound), ``rmse``, the fitted rates
        ``alpha`` (|E Y_l| ~ 2^-alpha l), ``beta`` (Var Y_l ~ 2^-beta l), ``gamma``
        (cost ~ 2^gamma l), ``alpha_bias`` (the rate the bias test used: the fit capped
        at the scheme's ``weak_order``), the worst ``consistency`` and ``kurtosis`` over
        the levels, ``levels``, ``met`` and ``notes`` (a capped alpha, a failed check, a
        kurtosis above 100). Empty otherwise.
    """

    def __init__(self, raw: dict[str, Any], scene: str | None = None) -> None:
        #: The scene's name (built-in name or file stem), for titles; None if unnamed.
        self.scene: str | None = scene
        self.plan: dict[str, Any] = raw["plan"]
        self.moments: pl.DataFrame = _nan_to_null(_frame(raw["moments"], {"t": pl.Float64}))
        self.events: pl.DataFrame = _nan_to_null(_frame(
            raw["events"],
            {"t": pl.Float64, "event": pl.String, "count": pl.UInt64, "n": pl.UInt64,
             "fraction": pl.Float64, "sem": pl.Float64, "t_hit_mean": pl.Float64,
             "t_hit_std": pl.Float64, "t_hit_sem": pl.Float64},
        ))
        self.paths: pl.DataFrame = _frame(
            raw["paths"],
            {"path": pl.UInt64, "t": pl.Float64, "variable": pl.String, "value": pl.Float64},
        )
        self.stop: dict[str, Any] = dict(raw.get("stop", {}))
        target = _frame(
            raw.get("target", {}),
            {"t": pl.Float64, "variable": pl.String, "n": pl.UInt64, "mean": pl.Float64,
             "sem": pl.Float64, "limit": pl.Float64, "met": pl.Boolean},
        )
        if target.height:
            target = target.with_columns(pl.col("met").cast(pl.Boolean))
        self.target: pl.DataFrame = target
        self.work: pl.DataFrame = _nan_to_null(_frame(raw.get("work", {}), {"t": pl.Float64}))
        self.histograms: pl.DataFrame = _nan_to_null(_frame(
            raw["histograms"],
            {"t": pl.Float64, "variable": pl.String, "bin_lo": pl.Float64,
             "bin_hi": pl.Float64, "count": pl.UInt64, "density": pl.Float64,
             "sem": pl.Float64},
        ))
        self.profile_table: pl.DataFrame = _nan_to_null(_frame(
            raw.get("profiles", {}), {"t": pl.Float64, "shell": pl.UInt64}
        ))
        self.levels: pl.DataFrame = _frame(
            raw.get("levels", {}),
            {"level": pl.UInt64, "dt": pl.Float64, "n": pl.UInt64, "cost": pl.Float64,
             "t": pl.Float64, "variable": pl.String, "mean_p": pl.Float64,
             "var_p": pl.Float64, "mean_y": pl.Float64, "var_y": pl.Float64},
        )
        self.mlmc: pl.DataFrame = _nan_to_null(_frame(raw.get("mlmc", {}),
                                                      {"quantity": pl.String}))

    def profiles(self, t: float) -> pl.DataFrame:
        """The temperature profile T(r) at output time ``t`` (s): one row per
        shell, from the pore surface outwards, with the ensemble mean, std, sem
        and quantiles of the shell temperature (K, columns ``T_*``) and of its
        radius (m, ``r_*``). ``t`` must be one of the output times (to 1e-9
        relative)."""
        if self.profile_table.height == 0:
            raise ValueError(
                "no profiles were recorded: run a thermal scene with output.profiles = true"
            )
        times = self.profile_table["t"].unique(maintain_order=True).to_numpy()
        k = int(abs(times - t).argmin())
        if abs(times[k] - t) > 1e-9 * max(abs(t), abs(times[k])):
            raise ValueError(
                f"t = {t!r} s is not an output time; the nearest is {times[k]!r} s"
            )
        return self.profile_table.filter(pl.col("t") == times[k]).sort("shell")

    @property
    def diagnostics(self) -> dict[str, Any]:
        """Run diagnostics. ``energy_balance``: for runs that track energies (thermal
        runs always do; others when ``balance`` and ``work`` are output variables),
        the largest |mean(work + noise_work - kinetic - heat)| over the output times (J)
        and that relative to the largest |mean work|, so integration drift is visible
        (``contains`` names the terms; noise_work, the random stress's work on the wall,
        enters when the run has noise); None when the variant does not track energies.
        ``steps``: for adaptive runs, the steps each path took and had rejected (see
        :meth:`_steps`); else None."""
        out: dict[str, Any] = {"variant": self.plan["variant"]}
        m = self.moments
        if "balance" in self.variables and "work" in self.variables:
            bal = m.filter(pl.col("variable") == "balance")["mean"].abs().max()
            work = m.filter(pl.col("variable") == "work")["mean"].abs().max()
            rel = float(bal) / float(work) if work else float("nan")  # type: ignore[arg-type]
            terms = "work + noise_work" if "noise_work" in self.variables else "work"
            out["energy_balance"] = {"max_abs_residual_J": float(bal),  # type: ignore[arg-type]
                                     "relative": rel,
                                     "contains": f"{terms} - kinetic - heat"}
        else:
            out["energy_balance"] = None
        out["steps"] = self._steps()
        out["mlmc"] = self._mlmc()
        return out

    def _mlmc(self) -> dict[str, Any] | None:
        """MLMC runs: levels used, total samples and model steps, the fitted rates
        alpha, beta, gamma of the first target quantity with the alpha its bias test
        used and its notes, and every row of ``mlmc``."""
        if self.mlmc.height == 0:
            return None
        # The first target quantity whose rates could be fitted (a deterministic
        # cell such as t = 0 has none).
        fitted = self.mlmc.filter(pl.col("beta").is_not_null() & (pl.col("moment") != "fraction"))
        first = (fitted if fitted.height else self.mlmc).row(0, named=True)
        per_level = self.levels.unique("level", keep="first", maintain_order=True)
        return {
            "levels": int(first["levels"]),
            "samples": int(per_level["n"].sum()),
            "path_steps": float((per_level["n"].cast(pl.Float64) * per_level["cost"]).sum()),
            "alpha": first["alpha"], "beta": first["beta"], "gamma": first["gamma"],
            "alpha_bias": first["alpha_bias"], "notes": first["notes"],
            "quantities": self.mlmc.to_dicts(),
        }

    def _steps(self) -> dict[str, float] | None:
        """Adaptive runs: steps per path taken and rejected by the last output
        time (mean, min, max over the paths in the statistics), and their totals."""
        if "steps" not in self.variables:
            return None
        m = self.moments
        t_last = m["t"].max()
        row = m.filter((pl.col("t") == t_last) & (pl.col("variable") == "steps"))
        rej = m.filter((pl.col("t") == t_last) & (pl.col("variable") == "rejected"))
        n = int(row["n"][0])
        return {
            "accepted_mean": float(row["mean"][0]), "accepted_min": float(row["min"][0]),
            "accepted_max": float(row["max"][0]), "rejected_mean": float(rej["mean"][0]),
            "accepted_total": float(row["mean"][0]) * n,
            "rejected_total": float(rej["mean"][0]) * n, "paths": float(n),
        }

    @property
    def variables(self) -> list[str]:
        return self.moments["variable"].unique(maintain_order=True).to_list()

    @property
    def quantile_columns(self) -> list[str]:
        return [c for c in self.moments.columns if c.startswith("q")]

    def write(self, path: str | os.PathLike[str]) -> list[Path]:
        """Write the tables; the format comes from the suffix (.parquet, .csv or
        .json), as in ``stochpore run --out``. The moments go to ``path``; events and
        the other tables beside it as ``STEM.events.EXT``, ``STEM.paths.EXT``,
        ``STEM.histograms.EXT``, ``STEM.profiles.EXT``, ``STEM.target.EXT`` and
        ``STEM.work.EXT``, and for MLMC runs ``STEM.levels.EXT`` and ``STEM.mlmc.EXT``
        (those that are not empty). A .json file holds the plan and
        every table in one object (columns as arrays, empty cells as null). Returns
        the files written."""
        p = Path(path)
        ext = p.suffix.lower()
        if ext not in (".parquet", ".csv", ".json"):
            raise ValueError(f"Result.write: unknown suffix {p.suffix!r}; use .parquet, .csv "
                             f"or .json")
        tables = {"moments": self.moments, "events": self.events, "paths": self.paths,
                  "histograms": self.histograms, "profiles": self.profile_table,
                  "target": self.target, "work": self.work, "levels": self.levels,
                  "mlmc": self.mlmc}
        if ext == ".json":
            # The plan and the five tables always, as the Rust CLI writes them.
            doc: dict[str, Any] = {"plan": self.plan}
            for i, (name, frame) in enumerate(tables.items()):
                if i < 5 or frame.height:
                    doc[name] = json_columns(frame)
            p.write_text(json.dumps(doc, indent=2), encoding="utf-8")
            return [p]
        out = [(self.moments, p), (self.events, p.with_name(f"{p.stem}.events{ext}"))]
        out += [(frame, p.with_name(f"{p.stem}.{name}{ext}"))
                for name, frame in list(tables.items())[2:] if frame.height]
        for frame, target in out:
            if ext == ".parquet":
                frame.write_parquet(target)
            else:
                frame.write_csv(target)
        return [t for _, t in out]

    def plot(
        self,
        variable: str = "a",
        ax: Axes | None = None,
        band: tuple[str, str] | None = None,
        paths: bool = True,
    ) -> Axes:
        """Plot one variable against time: the mean, a +-1 std band (clipped to the
        variable's physical domain, e.g. a >= 0, 0 <= porosity <= 1), a quantile band
        (default: the outermost requested quantiles) and the sampled paths. Axes are
        in readable units (ns, µm, GPa, ...); the title names the scene."""
        import matplotlib.pyplot as plt

        if variable not in self.variables:
            raise ValueError(f"variable {variable!r} was not recorded; have {self.variables}")
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4))
        m = self.moments.filter(pl.col("variable") == variable).sort("t")
        t_raw = m["t"].to_numpy()
        tscale, tunit = unit_scale("s", t_raw, largest=0)
        t = t_raw * tscale
        mean, std = m["mean"].to_numpy(), m["std"].to_numpy()
        lo_dom, hi_dom = DOMAIN.get(variable, (-math.inf, math.inf))
        lower = np.clip(mean - std, lo_dom, hi_dom)
        upper = np.clip(mean + std, lo_dom, hi_dom)
        clipped = bool(np.any(lower > mean - std) | np.any(upper < mean + std))
        qs = self.quantile_columns
        band = band or ((qs[0], qs[-1]) if len(qs) >= 2 else None)
        sp = (self.paths.filter(pl.col("variable") == variable)
              if paths and self.paths.height else None)
        shown = [mean, lower, upper]
        if band is not None:
            shown += [m[band[0]].to_numpy(), m[band[1]].to_numpy()]
        if sp is not None:
            shown.append(sp["value"].to_numpy())
        unit = UNITS.get(variable, "")
        yscale, yunit = unit_scale(unit, np.concatenate(shown))
        label = "mean ± std" + (" (clipped to the domain)" if clipped else "")
        ax.fill_between(t, lower * yscale, upper * yscale, alpha=0.25, color="C0", label=label)
        if band is not None:
            lo, hi = band
            ax.plot(t, m[lo].to_numpy() * yscale, "--", color="C1", lw=1)
            ax.plot(t, m[hi].to_numpy() * yscale, "--", color="C1", lw=1, label=f"{lo}-{hi}")
        if sp is not None:
            for i, (_, g) in enumerate(sp.group_by("path", maintain_order=True)):
                g = g.sort("t")
                ax.plot(g["t"].to_numpy() * tscale, g["value"].to_numpy() * yscale,
                        color="0.4", lw=0.6, label="sample paths" if i == 0 else None)
        ax.plot(t, mean * yscale, color="C0", lw=2, label="mean")
        ax.set_xlabel(f"t ({tunit})")
        ax.set_ylabel(f"{variable} ({yunit})" if yunit else variable)
        ax.ticklabel_format(axis="y", useOffset=False)
        n = self.stop.get("paths") or self.plan.get("paths")
        name = self.scene or self.plan.get("variant", "run")
        ax.set_title(f"{name}: {variable}, {n} paths" if n else f"{name}: {variable}")
        ax.legend(loc="best", fontsize="small")
        return ax

    def plot_levels(self, variable: str | None = None, t: float | None = None,
                    axes: Any = None) -> Any:
        """MLMC runs: three panels against the level l for one target cell (default:
        the first; ``variable`` and ``t`` (s) pick another): log2 of Var P_l and
        Var Y_l, log2 of |E P_l| and |E Y_l| (both in the variable's SI unit), and the
        samples N_l (log scale). The fitted alpha, beta, gamma are in the titles.
        Returns the three Axes."""
        import matplotlib.pyplot as plt

        if self.levels.height == 0:
            raise ValueError("no level table: run a scene with [ensemble] estimator = \"mlmc\"")
        lv = self.levels
        if variable is not None:
            lv = lv.filter(pl.col("variable") == variable)
            if lv.height == 0:
                raise ValueError(f"variable {variable!r} has no levels; have "
                                 f"{self.levels['variable'].unique().to_list()}")
        times = lv["t"].unique(maintain_order=True).to_numpy()
        tk = times[0] if t is None else times[int(abs(times - t).argmin())]
        if t is not None and abs(tk - t) > 1e-9 * max(abs(t), abs(tk)):
            raise ValueError(f"t = {t!r} s is not a level-table time; have {times.tolist()}")
        rows = lv.filter(pl.col("t") == tk)
        rows = rows.filter(pl.col("variable") == rows["variable"][0]).sort("level")
        name = str(rows["variable"][0])
        if axes is None:
            _, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        lvl = rows["level"].to_numpy()
        with np.errstate(divide="ignore"):
            axes[0].plot(lvl, np.log2(rows["var_p"].to_numpy()), "o-", label="P_l")
            axes[0].plot(lvl[1:], np.log2(rows["var_y"].to_numpy()[1:]), "s--",
                         label="Y_l = P_l - P_(l-1)")
            axes[1].plot(lvl, np.log2(np.abs(rows["mean_p"].to_numpy())), "o-", label="P_l")
            axes[1].plot(lvl[1:], np.log2(np.abs(rows["mean_y"].to_numpy()[1:])), "s--",
                         label="Y_l")
        axes[2].semilogy(lvl, rows["n"].to_numpy(), "o-")
        fit = self.mlmc.filter(pl.col("quantity").str.starts_with(f"{name} at"))
        rate = fit.row(0, named=True) if fit.height else {"alpha": None, "beta": None,
                                                           "gamma": None}

        def fmt(x: Any) -> str:
            return "-" if x is None else f"{x:.2f}"

        unit = UNITS.get(name, "")
        axes[0].set_title(f"variance (beta = {fmt(rate['beta'])})")
        axes[0].set_ylabel(f"log2 variance ({unit}^2)")
        axes[1].set_title(f"mean (alpha = {fmt(rate['alpha'])})")
        axes[1].set_ylabel(f"log2 |mean| ({unit})")
        axes[2].set_title(f"samples (gamma = {fmt(rate['gamma'])})")
        axes[2].set_ylabel("N_l")
        for ax in axes:
            ax.set_xlabel("level l")
        axes[0].legend(fontsize="small")
        axes[1].legend(fontsize="small")
        scene = self.scene or self.plan.get("variant", "run")
        axes[0].figure.suptitle(f"{scene}: MLMC levels of {name} at t = {tk:.4g} s")
        return axes

    def __repr__(self) -> str:
        p = self.plan
        return (
            f"Result(variant={p['variant']!r}, paths={p['paths']}, steps={p['steps']}, "
            f"times={p['output_times']}, variables={self.variables})"
        )
