"""From flight rows to the table: per scenario and turbulence level, P(enter a box) with its 95 % Clopper–Pearson
interval, clearance percentiles, goal miss p95 and the worst seed with the command that replays it.

Computed from the CSV rows (not from reports in memory), so a resumed sweep and an uninterrupted one give the
same table by construction of the same rows.  Flights that could not be flown (``status == "error"``, e.g. no
trim at the start in that wind) are counted apart and left out of n.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import asdict, dataclass

import numpy as np
from scipy.stats import beta

CONFIDENCE = 0.95


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact (Clopper–Pearson) two-sided interval for a binomial proportion: ``k`` events in ``n`` trials."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= k <= n:
        raise ValueError(f"clopper_pearson needs 0 <= k <= n, got k={k}, n={n}")
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi


@dataclass(frozen=True)
class GroupStats:
    """One line of the table.  Clearances and goal miss in metres; ``p_enter*`` as fractions."""

    scenario: str
    turbulence: str
    flights: int
    not_flyable: int
    failed: int
    entered_box: int
    p_enter: float
    p_enter_ci95_lo: float
    p_enter_ci95_hi: float
    clearance_p1_m: float
    clearance_p5_m: float
    clearance_median_m: float
    goal_miss_p95_m: float
    worst_seed: int | None
    worst_clearance_m: float
    worst_wind_m_s: float
    worst_wind_from_deg: float
    replay: str

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


def replay_command(replay_args: list[str], turbulence: str, seed: int, wind: str, wind_dir: str) -> str:
    """The exact ``mavplan validate`` command that flies this flight again."""
    args = ["mavplan", "validate", *replay_args, "--wind", wind, "--wind-dir-deg", wind_dir,
            "--turbulence", turbulence, "--seed", str(seed)]
    return " ".join(shlex.quote(a) for a in args)


def _pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if len(x) else math.nan


def group_stats(rows: list[dict[str, str]], scenario: str, turbulence: str, replay_args: list[str]) -> GroupStats:
    """The table line of the rows of one scenario at one turbulence level."""
    mine = [r for r in rows if r["scenario"] == scenario and r["turbulence"] == turbulence]
    flown = [r for r in mine if r["status"] != "error"]
    n = len(flown)
    k = sum(int(r["entered_box"]) for r in flown)
    lo, hi = clopper_pearson(k, n)
    clear = np.array([float(r["min_clearance_m"]) for r in flown])
    miss = np.array([float(r["goal_miss_m"]) for r in flown])
    worst = min(flown, key=lambda r: (float(r["min_clearance_m"]), int(r["seed"])), default=None)
    return GroupStats(
        scenario=scenario, turbulence=turbulence, flights=n, not_flyable=len(mine) - n,
        failed=sum(r["status"] == "fail" for r in flown), entered_box=k,
        p_enter=k / n if n else math.nan, p_enter_ci95_lo=lo, p_enter_ci95_hi=hi,
        clearance_p1_m=_pct(clear, 1), clearance_p5_m=_pct(clear, 5), clearance_median_m=_pct(clear, 50),
        goal_miss_p95_m=_pct(miss, 95),
        worst_seed=int(worst["seed"]) if worst else None,
        worst_clearance_m=float(worst["min_clearance_m"]) if worst else math.nan,
        worst_wind_m_s=float(worst["wind_m_s"]) if worst else math.nan,
        worst_wind_from_deg=float(worst["wind_from_deg"]) if worst else math.nan,
        replay=replay_command(replay_args, turbulence, int(worst["seed"]), worst["wind_m_s"],
                              worst["wind_from_deg"]) if worst else "",
    )


def format_table(groups: list[GroupStats]) -> str:
    """The printed table: one line per scenario and level, then the replay command of each worst seed."""
    head = (f"{'scenario':<14} {'turbulence':<10} {'flights':>7} {'entered':>7} {'P(enter) [95% CI]':>24} "
            f"{'clr p1':>7} {'clr p5':>7} {'clr med':>7} {'miss p95':>8} {'worst seed':>10}")
    lines = [head, "-" * len(head)]
    for g in groups:
        p = "—" if g.flights == 0 else f"{g.p_enter:.3f} [{g.p_enter_ci95_lo:.3f}, {g.p_enter_ci95_hi:.3f}]"
        nf = f" ({g.not_flyable} not flyable)" if g.not_flyable else ""
        lines.append(f"{g.scenario:<14} {g.turbulence:<10} {g.flights:>7} {g.entered_box:>7} {p:>24} "
                     f"{g.clearance_p1_m:>+7.2f} {g.clearance_p5_m:>+7.2f} {g.clearance_median_m:>+7.2f} "
                     f"{g.goal_miss_p95_m:>8.2f} {'' if g.worst_seed is None else g.worst_seed:>10}{nf}")
    lines.append("")
    lines.append("clearance (clr) = the flight's closest approach to a real box, m (negative: inside); "
                 "miss = closest approach to the goal, m")
    for g in groups:
        if g.replay:
            lines.append(f"worst {g.scenario} {g.turbulence} ({g.worst_clearance_m:+.2f} m): {g.replay}")
    return "\n".join(lines)


def gate(groups: list[GroupStats], max_p_enter: float, use: str = "upper") -> list[str]:
    """The groups whose P(enter) (``use="estimate"``) or its 95 % upper bound (``"upper"``) exceeds the threshold."""
    bad = []
    for g in groups:
        if g.flights == 0:
            continue
        value = g.p_enter_ci95_hi if use == "upper" else g.p_enter
        if value > max_p_enter:
            what = "95% upper bound of P(enter)" if use == "upper" else "P(enter)"
            bad.append(f"{g.scenario} {g.turbulence}: {what} {value:.3f} > --max-p-enter {max_p_enter:g} "
                       f"({g.entered_box} of {g.flights} flights entered a box)")
    return bad
