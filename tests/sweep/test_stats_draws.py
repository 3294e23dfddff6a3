"""Pure parts of the sweep: seeded draws, the Clopper–Pearson interval, the gate, the results file."""

from __future__ import annotations

import math

import pytest

from mavplan.errors import InputError
from mavplan.sweep import results as res
from mavplan.sweep.draws import Range, Weather, draw_weather, parse_levels, parse_range, weather_grid
from mavplan.sweep.stats import clopper_pearson, gate, group_stats


def test_draws_are_reproducible_within_range_and_shared_across_levels():
    wind, wdir = Range(0.0, 8.0), Range(0.0, 360.0)
    a = weather_grid(range(200), ("none", "moderate"), wind, wdir)
    b = weather_grid(range(200), ("none", "moderate"), wind, wdir)
    assert a == b
    speeds = [w.wind_m_s for w in a[:200]]
    assert all(0.0 <= s <= 8.0 for s in speeds) and all(0.0 <= w.wind_from_deg < 360.0 for w in a)
    assert 3.0 < sum(speeds) / len(speeds) < 5.0          # uniform on 0..8: mean 4
    assert len(set(speeds)) > 150                          # really drawn per seed
    # the same seed draws the same wind at every level (levels compared on the same winds)
    assert [(w.wind_m_s, w.wind_from_deg) for w in a[:200]] == [(w.wind_m_s, w.wind_from_deg) for w in a[200:]]
    assert draw_weather(7, "light", Range(5.0, 5.0), wdir).wind_m_s == 5.0
    assert draw_weather(7, "light", wind, wdir) == Weather(a[7].wind_m_s, a[7].wind_from_deg, "light", 7)


@pytest.mark.parametrize("text, option, message", [
    ("8:0", "--wind", "LO <= HI"), ("a:b", "--wind", "numbers"), ("1:2:3", "--wind", "LO:HI"),
    ("-1:3", "--wind", ">= 0"), ("nan", "--wind-dir-deg", "finite"),
])
def test_bad_ranges_are_one_line_errors_naming_the_option(text, option, message):
    with pytest.raises(InputError, match=message) as exc:
        parse_range(text, option, lo_min=0.0 if option == "--wind" else None)
    assert option in str(exc.value) and "\n" not in str(exc.value)


def test_levels():
    assert parse_levels("none, light,moderate") == ("none", "light", "moderate")
    for bad in ("", "calm", "none,none"):
        with pytest.raises(InputError, match="--turbulence"):
            parse_levels(bad)


def test_clopper_pearson_matches_the_closed_forms():
    # k = 0: upper bound 1 - (a/2)^(1/n); k = n: lower bound (a/2)^(1/n)
    lo, hi = clopper_pearson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-9)
    lo, hi = clopper_pearson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 10), rel=1e-9)
    # a textbook value: 5 of 20 → [0.0866, 0.4910]
    lo, hi = clopper_pearson(5, 20)
    assert (round(lo, 4), round(hi, 4)) == (0.0866, 0.491)
    assert clopper_pearson(0, 0) == (0.0, 1.0)


def _row(seed, clearance, level="moderate", status=None, miss=3.0):
    status = status or ("fail" if clearance <= 0 else "pass")
    row = {c: "" for c in res.COLUMNS}
    row.update(scenario="s", turbulence=level, seed=str(seed), wind_m_s="1.00", wind_from_deg="90.0", status=status,
               entered_box="" if status == "error" else str(int(clearance <= 0)),
               min_clearance_m="" if status == "error" else f"{clearance:.4f}",
               goal_miss_m="" if status == "error" else f"{miss:.4f}")
    return row


def test_group_stats_counts_entries_and_leaves_unflyable_flights_out():
    rows = [_row(i, c) for i, c in enumerate([2.0, -0.5, 1.0, -3.0, 0.5])] + [_row(9, 0, status="error")]
    g = group_stats(rows, "s", "moderate", ["m.toml"])
    assert (g.flights, g.not_flyable, g.entered_box, g.failed) == (5, 1, 2, 2)
    assert g.p_enter == pytest.approx(0.4)
    assert (g.p_enter_ci95_lo, g.p_enter_ci95_hi) == clopper_pearson(2, 5)
    assert g.worst_seed == 3 and g.worst_clearance_m == -3.0
    assert g.clearance_median_m == pytest.approx(0.5)
    assert g.replay == ("mavplan validate m.toml --wind 1.00 --wind-dir-deg 90.0 --turbulence moderate --seed 3")
    # the gate: upper bound 0.853 > 0.5 fails; the estimate 0.4 does not
    assert gate([g], 0.5, "upper") and not gate([g], 0.5, "estimate")
    assert gate([g], 0.3, "estimate")
    empty = group_stats(rows, "s", "light", ["m.toml"])
    assert empty.flights == 0 and math.isnan(empty.p_enter) and not gate([empty], 0.0)


def test_results_file_drops_a_cut_short_row_and_refuses_other_winds(tmp_path):
    f = res.ResultsFile(tmp_path / "flights.csv")
    f.start()
    f.append([_row(0, 1.0), _row(1, -1.0)])
    with open(f.path, "a") as fh:
        fh.write("s,moderate,2,1.00,9")          # an interrupt in the middle of a row
    rows = f.read()
    assert [r["seed"] for r in rows] == ["0", "1"]
    f.append([_row(2, 0.7)])                      # appending after the cut drops the broken row
    assert [r["seed"] for r in f.read()] == ["0", "1", "2"]
    w = Weather(1.0, 90.0, "moderate", 1)
    kept = res.check_resumed(f.read(), {("s", "moderate", 1): w}, f.path)
    assert set(kept) == {("s", "moderate", 0), ("s", "moderate", 1), ("s", "moderate", 2)}
    with pytest.raises(InputError, match="other --wind"):
        res.check_resumed(f.read(), {("s", "moderate", 1): Weather(2.0, 90.0, "moderate", 1)}, f.path)
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="not a mavplan sweep results file"):
        res.ResultsFile(tmp_path / "other.csv").read()
