"""Plan until flown-safe (``mavplan plan SCEN --validate``): fly the mission calm and on seeded draws, grow the
margin of every obstacle (box, polygon or cylinder) a flight came too close to by the measured excursion, solve
again; once every flight is clear, grow the margins the seeded flights' lower tail says unseen flights would need.

One round: plan → mission → ``fly_many`` over the calm flight plus ``seeds`` draws (wind ``wind_m_s`` from a
direction drawn uniformly on 0–360° per seed, ``turbulence`` seeded by the seed; seeds 0..N-1, so seeds from N
on were never flown).  For each obstacle b (boxes, then solids: ``Scenario.margin_of``'s numbering), c_b = the
least clearance any flight kept to its real shape.  The round **passes** when every flight's verdict passes and
every c_b ≥ ``floor_m``.  Otherwise each obstacle with c_b < ``floor_m`` gets the margin ``margin_b + (floor_m −
c_b)``, rounded up to 0.1 m (``Scenario.with_margins``) and the next round solves again, up to ``max_rounds``.

The tail allowance (``tail_z`` = Z, default 2.33; 0 turns it off): a passing round is returned only when, for every
obstacle some flight came within ``APPROACH_M`` of the floor (c_b < floor_m + APPROACH_M), t_b = median − Z·σ̂ of
the N seeded flights' least clearances to it (σ̂ = 1.4826 × their median absolute deviation) is ≥ ``floor_m`` too;
otherwise those obstacles grow by ``floor_m − t_b`` and the loop goes on.  Why: 20 draws that all pass say little
about a 5 % tail (0.95^20 = 36 % of such samples show none of it), so the flights never flown are judged by a fit.
For an obstacle the flights pass close to, a flight's least clearance is the planned clearance minus its
excursion towards it, and over the draws (wind direction, turbulence) it spread nearly normally: gen-5 of
``bench/flyable_validate.py`` at its 2 m margin, 100 unseen seeds: median 4.65 m, σ̂ 3.79 m (std 3.55 m), 8 below
0 m against the normal's 10 %.  Its 20 seeded flights: least +1.17 m, median 3.62 m, σ̂ 3.08 m, t = −3.56 m.
Z = 2.33 is the normal's 1-in-100 flight: with t_b ≥ the floor an unseen flight enters with P ≤ Φ(−2.33 −
floor/σ) < 1 %.  Median and MAD, not mean and std: a few flights on other paths far from the obstacle move them by
at most one order statistic each, where one flight 40 m out multiplies the std.  The whole sample's spread, not
only its lowest order statistics: gen-5's five lowest (1.17–1.64 m) were a tight lucky draw (no seed had wind from
170–243°, where the unseen entries were): a normal fit of the lower half (Blom scores) puts its 1-in-100 flight at
+0.26 m (no growth, 8/100 unseen entries), an exponential tail over the 5 lowest at −0.78 m (1.3 m of growth,
while 2 of those 100 unseen flights went deeper than 1.3 m).
Obstacles no flight came within ``APPROACH_M`` of are not fitted: their spread measures flights on paths far from
them, not excursions a margin cures (paper-2-fw's obstacle-3: least clearances 17–88 m, mean − 2.33·std −3.0 m;
under that rule its margin grew 9.1 → 30.1 m over six rounds with identical flights, the plan far from it, until
no plan existed).  The fit is judged only on a round whose every flight passed: while a flight enters, its own
excursion is the evidence and the round's spread mostly measures that flight.  If growing for the tail leaves no
plan or mission or brings a failure no margin cures, the next round tries half that growth (then a quarter, ...,
down to 0.1 m, within ``max_rounds``); when none works, or the rounds are used up, the last passing round's mission is
returned (it kept the floor on every flight flown; ``SafeResult.tail_met`` is False and stderr says why): the
allowance never costs a mission the least flown clearance accepts.

What a flight must show: the calm flight passes the whole verdict (``mavplan.validate``: clearance, ground, the goal
within the margin, the accelerations and the envelope).  A flight in wind or turbulence must keep the floor to every
real obstacle, stay above the ground (and the floor height) and reach the goal's waypoint; how far it passes from the
goal point is reported (the worst such miss, on stderr and in ``Round.worst_goal_miss_m``), not failed, because
a margin cannot cure it and a fixed wing in a 5 m/s crosswind passes a few metres off any point it is sent to.
A calm flight over an acceleration or envelope limit lowers ``bank_max_deg`` one degree under the mission's
ROLL_LIMIT_DEG and solves again (``_gentler``).  A failure no margin can cure (a calm flight that fails otherwise,
a windy one that never reaches the goal or hits the ground while no obstacle is too close, or weather in which the
start state cannot be flown) ends the loop at once.
No mission passes → ``ValidationFailed`` (exit 8); nothing is written by the caller.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from dataclasses import dataclass, replace
from typing import Callable

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.core.turning import envelope_roll_limit_deg
from mavplan.errors import EnvelopeError, InputError, MavplanError, ValidationFailed
from mavplan.mission.items import Mission
from mavplan.plan.solve import plan
from mavplan.sweep.draws import LEVELS, WIND_MAX_M_S, Range, Weather, draw_weather
from mavplan.sweep.engine import FlightError, FlightTask, fly_many
from mavplan.sweep.options import FLOOR_M, GROWTH_STEP_M, ROUNDS, TAIL_Z
from mavplan.validate import ENTERS, ValidationReport, obstacle_names

APPROACH_M = 5.0
"""The tail allowance fits only obstacles some flight came within this much of the floor (m): farther ones' spread
measures other paths, not the excursions a margin cures (module docstring)."""
MAD_TO_STD = 1.4826
"""σ of a normal sample = 1.4826 × its median absolute deviation (1 / Φ⁻¹(3/4))."""

@dataclass(frozen=True)
class Round:
    """One plan-and-fly round: the margins planned with and the least clearance flown (m), per obstacle (boxes,
    then solids: ``Scenario.margin_of``'s numbering), and what the flights showed."""

    margins_m: tuple[float, ...]
    flights: int
    failed: int
    min_clearance_m: tuple[float, ...]
    worst: ValidationReport
    worst_weather: Weather
    passed: bool
    worst_goal_miss_m: float = 0.0
    """The largest goal miss of the flights in wind or turbulence (reported, not failed)."""
    tail_clearance_m: tuple[float, ...] = ()
    """Per obstacle, t_b = mean − Z·std of the seeded flights' least clearances (m); inf where not fitted (no
    flight within ``APPROACH_M`` of the floor, Z 0, or fewer than 3 seeds)."""
    tail_met: bool = True
    """Every t_b ≥ the floor (the tail allowance; judged on a passing round)."""


@dataclass(frozen=True)
class SafeResult:
    """The mission that passed: its scenario (with the final margins), trajectory, mission and the rounds."""

    scenario: Scenario
    trajectory: Trajectory
    mission: Mission
    rounds: tuple[Round, ...]
    chosen: int = -1
    """Index into ``rounds`` of the round whose mission this is (the last, unless growing for the tail failed)."""

    @property
    def margins_m(self) -> tuple[float, ...]:
        return self.rounds[self.chosen].margins_m

    @property
    def tail_met(self) -> bool:
        """The chosen round also met the tail allowance (False: kept because growing for it failed)."""
        return self.rounds[self.chosen].tail_met


def validation_weathers(wind_m_s: float, turbulence: str, seeds: int) -> list[Weather]:
    """The calm flight, then seeds 0..seeds-1: ``wind_m_s`` from a direction uniform on [0, 360), ``turbulence``."""
    calm = Weather(0.0, 0.0, "none", 0)
    return [calm] + [draw_weather(s, turbulence, Range(wind_m_s, wind_m_s), Range(0.0, 360.0)) for s in range(seeds)]


def _describe(w: Weather) -> str:
    if w.wind_m_s == 0 and w.turbulence == "none":
        return "calm"
    return f"wind {w.wind_m_s:g} m/s from {w.wind_from_deg:g}°, {w.turbulence} turbulence, seed {w.seed}"


def plan_until_safe(scenario: Scenario, make_mission: Callable[[Scenario, Trajectory], Mission], *,
                    wind_m_s: float = 5.0, turbulence: str = "moderate", seeds: int = 20, floor_m: float = FLOOR_M,
                    max_rounds: int = ROUNDS, tail_z: float = TAIL_Z, time_limit_s: float = 60.0,
                    formulation: str = "mavplan",
                    workers: int | None = None, scheduler: str | None = None, quiet: bool = False) -> SafeResult:
    """Plan, build the mission, fly it calm and on ``seeds`` draws; grow margins until every flight is clear and
    the tail allowance (``tail_z``) is met, or keep the last all-clear mission when growing for it fails."""
    if not (math.isfinite(wind_m_s) and 0 <= wind_m_s <= WIND_MAX_M_S):
        raise InputError(f"--wind must be within 0–{WIND_MAX_M_S:g} m/s, got {wind_m_s}")
    if turbulence not in LEVELS:
        raise InputError(f"--turbulence must be one of {', '.join(LEVELS)}, got {turbulence!r}")
    if seeds < 0:
        raise InputError(f"--seeds must be >= 0, got {seeds}")
    if not (math.isfinite(floor_m) and floor_m >= 0):
        raise InputError(f"--clearance-floor-m must be >= 0 m, got {floor_m}")
    if not (math.isfinite(tail_z) and tail_z >= 0):
        raise InputError(f"--tail-z must be >= 0, got {tail_z}")
    if max_rounds < 1:
        raise InputError(f"--validate-rounds must be >= 1, got {max_rounds}")
    weathers = validation_weathers(wind_m_s, turbulence, seeds)
    current = scenario
    rounds: list[Round] = []
    names = obstacle_names(scenario)
    passing: tuple[int, Scenario, Trajectory, Mission] | None = None   # the last round every flight passed
    tail_growth: dict[int, float] = {}   # what the tail asked of that round's margins (m), halved on each failure

    def retry(why: str) -> Scenario | None:
        """After a failure ``why`` following growth for the tail: the passing round's scenario with half that
        growth (None: nothing to halve, or no round passed)."""
        nonlocal tail_growth
        if not passing or all(d <= GROWTH_STEP_M for d in tail_growth.values()):
            return None
        tail_growth = {b: _step_up(d / 2) for b, d in tail_growth.items()}
        sc = passing[1]
        if not quiet:
            print(f"{scenario.name}: {why}; trying half the tail's growth", file=sys.stderr)
        return sc.with_margins({b: round(sc.margin_of(b) + d, 9) for b, d in tail_growth.items()})

    def settle(why: str) -> SafeResult:
        """The last passing round's mission, when growing for the tail allowance came to ``why``."""
        i, sc, tr, mi = passing
        if not quiet:
            print(f"{scenario.name}: keeping round {i + 1}'s mission (every flight kept the floor; the tail "
                  f"allowance is not met): {why}", file=sys.stderr)
        return SafeResult(sc, tr, mi, tuple(rounds), chosen=i)

    for k in range(1, max_rounds + 1):
        margins = tuple(current.margin_of(b) for b in range(len(names)))
        try:
            traj = plan(current, time_limit_s=time_limit_s, formulation=formulation, quiet=True)
            mission = make_mission(current, traj)
        except MavplanError as exc:
            if k == 1:   # the scenario as given: its own error (infeasible, bad option, ...)
                raise
            why = (f"with the margins {_margins_text(names, margins)} grown in round {k - 1} no mission can be "
                   f"made ({exc})")
            if (nxt := retry(why)) is not None:
                current = nxt
                continue
            if passing:
                return settle(why)
            raise ValidationFailed(f"{scenario.name}: no mission passes its validation flights: {why}") from None
        tasks = [FlightTask(scenario.name, current, mission, tuple(mission.params), w) for w in weathers]
        reports = fly_many(tasks, workers=workers, scheduler=scheduler, progress=not quiet)
        if isinstance(reports[0], FlightError) and reports[0].kind == "EnvelopeError":
            raise EnvelopeError(reports[0].message)   # not even the calm flight can start: exit 9
        unflown = [f"the flight in {_describe(w)} cannot be flown ({r.message})"
                   for w, r in zip(weathers, reports) if isinstance(r, FlightError)]
        if unflown:
            if (nxt := retry(unflown[0])) is not None:
                current = nxt
                continue
            if passing:
                return settle(unflown[0])
            raise ValidationFailed(f"{scenario.name}: no mission passes its validation flights: {unflown[0]}")
        clear = tuple(min(r.obstacles[b].min_clearance_m for r in reports) for b in range(len(names)))
        tails = tail_clearances(reports[1:], clear, floor_m, tail_z)
        i_worst = min(range(len(reports)), key=lambda i: (reports[i].min_clearance_m, i))
        blocking = [(w, why) for w, r in zip(weathers, reports) if (why := _blocking(current, w, r))]
        failed = sum(1 for w, r in zip(weathers, reports) if _blocking(current, w, r) or r.min_clearance_m < floor_m)
        ok = not blocking and all(c >= floor_m for c in clear)
        tail_ok = all(t >= floor_m for t in tails)
        miss = max((r.goal_miss_m for w, r in zip(weathers[1:], reports[1:])), default=0.0)
        rounds.append(Round(margins, len(reports), failed, clear, reports[i_worst], weathers[i_worst], ok, miss,
                            tails, tail_ok))
        if not quiet:
            worst = reports[i_worst]
            print(f"{scenario.name}: validation round {k}: margins {_margins_text(names, margins)}; "
                  f"{len(reports)} flights (calm + {seeds} × {wind_m_s:g} m/s, {turbulence}), {failed} failed; "
                  f"least clearance {worst.min_clearance_m:+.2f} m ({_describe(weathers[i_worst])}), judged with "
                  f"the tail {_tail_text(names, tails)}; worst goal miss in wind {miss:.1f} m",
                  file=sys.stderr)
        if ok:
            if tail_ok:
                return SafeResult(current, traj, mission, tuple(rounds))
            passing = (k - 1, current, traj, mission)
            tail_growth = {b: _step_up(floor_m - t) for b, t in enumerate(tails) if t < floor_m}
            grow = {b: round(margins[b] + d, 9) for b, d in tail_growth.items()}
        else:
            grow = {b: round(margins[b] + _step_up(floor_m - c), 9) for b, c in enumerate(clear) if c < floor_m}
        if not grow:
            w, why = blocking[0]
            if (gentler := _gentler(current, w, why)) is not None:
                if not quiet:
                    print(f"{scenario.name}: the flight in {_describe(w)} fails ({why}): bank_max_deg lowered to "
                          f"{gentler.vehicle.bank_max_deg:g} (ROLL_LIMIT_DEG, and the turns planned within it)",
                          file=sys.stderr)
                current = gentler
                continue
            why = f"the flight in {_describe(w)} fails ({why}), and no obstacle margin cures that"
            if (nxt := retry(why)) is not None:
                current = nxt
                continue
            if passing:
                return settle(why)
            raise ValidationFailed(f"{scenario.name}: no mission passes its validation flights: {why}")
        current = current.with_margins(grow)
    if passing:
        return settle(f"the tail allowance asks for more than {max_rounds} rounds")
    last = rounds[-1]
    raise ValidationFailed(f"{scenario.name}: no mission passes its validation flights in {max_rounds} rounds: the "
                           f"last (margins {_margins_text(names, last.margins_m)}) kept "
                           f"{last.worst.min_clearance_m:+.2f} m ({_describe(last.worst_weather)}; floor "
                           f"{floor_m:g} m), {last.failed} of {last.flights} flights failed")


def _gentler(scenario: Scenario, weather: Weather, why: str) -> Scenario | None:
    """``scenario`` with ``bank_max_deg`` one degree under its mission's ROLL_LIMIT_DEG when the calm flight failed
    on an acceleration or envelope limit (None otherwise, or at the 5° floor).  A calm flight over a limit is one
    that fell behind its plan and caught up at the roll limit (gen-5 of ``bench/flyable_flight.py``: 15.9° of bank
    at its 15° limit, p99 |a_x| 2.64 m/s² against 2.50): a lower limit lowers that catch-up, and the plan's turns
    (``mavplan.core.turning.planned_turn_accel_m_s2``) with it."""
    calm = weather.wind_m_s == 0 and weather.turbulence == "none"
    if not (calm and scenario.vehicle.has_envelope and ("acceleration p" in why or "leaves the envelope" in why)):
        return None
    bank = envelope_roll_limit_deg(scenario) - 1.0
    if bank < 5.0:
        return None
    return replace(scenario, vehicle=replace(scenario.vehicle, bank_max_deg=bank))


def _blocking(scenario: Scenario, weather: Weather, r: ValidationReport) -> str | None:
    """Why flight ``r`` fails its validation apart from the clearance floor (None: it does not).  The calm flight
    answers for the whole verdict; a flight in wind or turbulence for the ground, the floor and reaching the goal."""
    if weather.wind_m_s == 0 and weather.turbulence == "none":
        others = [f for f in r.failures if not f.startswith(ENTERS)]   # entries are the floor's business
        return others[0] if others else None
    floor = scenario.planner.floor_z_m or 0.0
    if r.min_height_m < max(0.0, floor):
        return f"the flown track goes down to {r.min_height_m:.2f} m, below the {'floor' if floor > 0 else 'ground'}"
    if r.end_reason != "goal":
        return next((f for f in r.failures if "did not reach" in f), f"the flight ended: {r.end_reason}")
    return None


def tail_clearances(seeded: list[ValidationReport], least_m: tuple[float, ...], floor_m: float,
                    z: float) -> tuple[float, ...]:
    """t_b per obstacle (m): ``_tail`` of the seeded flights for each obstacle whose least flown clearance
    ``least_m[b]`` is within ``APPROACH_M`` of ``floor_m``, inf for the others (not fitted)."""
    return tuple(_tail(seeded, b, z) if c < floor_m + APPROACH_M else math.inf for b, c in enumerate(least_m))


def _tail(seeded: list[ValidationReport], b: int, z: float) -> float:
    """median − z·σ̂ of the seeded flights' least clearances to obstacle ``b`` (m), σ̂ = ``MAD_TO_STD`` × the median
    absolute deviation from the median: a normal fit's 1-in-Φ(−z)⁻¹ flight whose centre and spread a few flights
    on other paths far away move by at most one order statistic each (mean and std they move without bound).
    inf with fewer than 3 flights or z 0."""
    values = [r.obstacles[b].min_clearance_m for r in seeded]
    if z <= 0 or len(values) < 3 or not all(map(math.isfinite, values)):
        return math.inf
    centre = statistics.median(values)
    spread = MAD_TO_STD * statistics.median(abs(v - centre) for v in values)
    return centre - z * spread


def _tail_text(names: list[str], tails: tuple[float, ...]) -> str:
    """The lowest fitted tail clearance and its obstacle, or that none was fitted."""
    fitted = [(t, n) for n, t in zip(names, tails) if math.isfinite(t)]
    if not fitted:
        return "(no obstacle within reach)"
    t, n = min(fitted)
    return f"{t:+.2f} m ({n})"


def _step_up(excursion_m: float) -> float:
    """The excursion rounded up to whole ``GROWTH_STEP_M`` (so a margin that only just fails still grows)."""
    return GROWTH_STEP_M * math.ceil(excursion_m / GROWTH_STEP_M - 1e-9)


MARGINS_LISTED = 8
"""Up to this many obstacles the margins line names each; beyond, it names those whose margin is not the most
common one and counts the rest (a city of 200 polygons)."""


def _margins_text(names: list[str], margins: tuple[float, ...]) -> str:
    """``tower 2.00 m, mast 3.10 m``: each obstacle's margin, or beyond ``MARGINS_LISTED`` obstacles only those
    not at the most common margin, then ``and 197 others 2.00 m``."""
    if len(names) <= MARGINS_LISTED:
        return ", ".join(f"{n} {m:.2f} m" for n, m in zip(names, margins))
    common = max(set(margins), key=margins.count)
    own = [f"{n} {m:.2f} m" for n, m in zip(names, margins) if m != common]
    rest = f"and {margins.count(common)} others" if own else f"all {len(names)}"
    return ", ".join(own + [f"{rest} {common:.2f} m"])


def from_args(args: argparse.Namespace, scenario: Scenario,
              make_mission: Callable[[Scenario, Trajectory], Mission]) -> SafeResult:
    """``plan_until_safe`` with the command line's options; prints the final margins and the worst flight."""
    res = plan_until_safe(scenario, make_mission, wind_m_s=args.wind, turbulence=args.turbulence, seeds=args.seeds,
                          floor_m=args.clearance_floor_m, max_rounds=args.validate_rounds, tail_z=args.tail_z,
                          time_limit_s=args.time_limit, formulation=getattr(args, "formulation", "mavplan"),
                          workers=args.workers, scheduler=args.scheduler,
                          quiet=args.quiet)
    if not args.quiet:
        last = res.rounds[res.chosen]
        names = obstacle_names(scenario)
        kept = "" if res.tail_met else f" (round {res.chosen + 1}'s mission, the tail allowance not met)"
        bank = res.scenario.vehicle.bank_max_deg
        bank_text = "" if bank == scenario.vehicle.bank_max_deg else f"; bank_max_deg {bank:g}"
        print(f"{scenario.name}: flown-safe after {len(res.rounds)} round(s){kept}: margins "
              f"{_margins_text(names, res.margins_m)}{bank_text}; worst flight {last.worst.min_clearance_m:+.2f} m "
              f"({_describe(last.worst_weather)})", file=sys.stderr)
    return res
