"""A generated city of building footprints as GeoJSON, shaped the way map tools export them.

    python bench/city_geojson.py OUT.geojson [--size-m 1000] [--features 60] [--seed 1]

What OpenStreetMap extracts, QGIS and overpass-turbo write, and what ``--obstacles`` must read:

- blocks on a street grid; in a block, a *terrace* of houses, each its own Feature, sharing party walls;
- *MultiPolygon* features whose parts share a wall (a house and its annex: invalid as OGC geometry, common
  in exports), and MultiPolygons of separate parts (a building split by a passage);
- *courtyard* buildings (a Polygon with a hole), L- and U-shaped footprints;
- rings closed (first point repeated), some clockwise (older tools), coordinates [lon, lat] to 7 decimals;
- heights as ``height_m`` (a number or a string like ``"24 m"``), some as ``z_max_m`` with a ``z_min_m``
  (a bridge-like part that starts above the ground).

The street along y = 0 from x = -size/2 to +size/2 has plazas at both ends for the start and the goal; the
buildings do stand across it, so the straight line is not free.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mavplan.core.geodesy import enu_to_geodetic  # noqa: E402
from mavplan.core.scenario import Origin  # noqa: E402

ORIGIN = Origin(47.397742, 8.545594, 488.0)
PITCH_M = 80.0  # street grid: 60 m blocks, 20 m streets
BLOCK_M = 60.0
PLAZA_M = 60.0  # free radius around the start and the goal


def _ring(origin: Origin, xy: list[tuple[float, float]], clockwise: bool) -> list[list[float]]:
    pts = list(xy)
    area2 = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]))
    if (area2 < 0) != clockwise:
        pts = pts[::-1]
    ll = enu_to_geodetic(origin, np.array([[x, y, 0.0] for x, y in pts]))
    ring = [[round(float(lon), 7), round(float(lat), 7)] for lat, lon, _ in ll]
    return ring + [ring[0]]


def _rect(x0: float, y0: float, w: float, h: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]


def _block_features(rng: np.random.Generator, origin: Origin, bx: float, by: float, kind: str,
                    count: int) -> list[dict]:
    """Features in the block whose south-west corner is (bx, by)."""
    cw = bool(rng.random() < 0.3)
    h = float(rng.uniform(8, 60))
    feats: list[dict] = []

    def feat(geom: dict, props: dict) -> None:
        feats.append({"type": "Feature", "id": f"way/{int(rng.integers(1e6, 1e9))}", "geometry": geom,
                      "properties": {"building": "yes", **props}})

    if kind == "terrace":  # houses side by side, sharing party walls, each its own feature
        widths = rng.uniform(8, 14, count)
        x = bx + 2.0
        depth = float(rng.uniform(10, 18))
        for i, w in enumerate(widths):
            if x + w > bx + BLOCK_M:
                break
            feat({"type": "Polygon", "coordinates": [_ring(origin, _rect(x, by + 2, float(w), depth), cw)]},
                 {"name": f"house {i}", "height_m": round(float(h + rng.uniform(-3, 3)), 1)})
            x += float(w)
    elif kind == "annex":  # MultiPolygon: a house and an annex sharing a wall
        w, d = float(rng.uniform(20, 35)), float(rng.uniform(15, 30))
        main = _rect(bx + 5, by + 5, w, d)
        annex = _rect(bx + 5 + w, by + 5, float(rng.uniform(6, 15)), d / 2)
        feat({"type": "MultiPolygon", "coordinates": [[_ring(origin, main, cw)], [_ring(origin, annex, cw)]]},
             {"height_m": f"{h:.0f} m"})
    elif kind == "split":  # MultiPolygon of two separate parts across a passage
        w = float(rng.uniform(15, 25))
        feat({"type": "MultiPolygon", "coordinates": [[_ring(origin, _rect(bx + 3, by + 10, w, 30), cw)],
                                                      [_ring(origin, _rect(bx + 3 + w + 6, by + 10, w, 30), cw)]]},
             {"z_max_m": round(h, 1)})
    elif kind == "courtyard":  # a Polygon with a hole
        outer = _rect(bx + 4, by + 4, 52, 52)
        inner = _rect(bx + 18, by + 18, 24, 24)
        feat({"type": "Polygon", "coordinates": [_ring(origin, outer, cw), _ring(origin, inner, not cw)]},
             {"name": "courtyard block", "height_m": round(h, 1)})
    elif kind == "L":
        a, b = float(rng.uniform(25, 50)), float(rng.uniform(25, 50))
        t = float(rng.uniform(8, 14))
        xy = [(bx + 5, by + 5), (bx + 5 + a, by + 5), (bx + 5 + a, by + 5 + t), (bx + 5 + t, by + 5 + t),
              (bx + 5 + t, by + 5 + b), (bx + 5, by + 5 + b)]
        feat({"type": "Polygon", "coordinates": [_ring(origin, xy, cw)]}, {"height_m": round(h, 1)})
    else:  # "bridge": a part starting above the street
        feat({"type": "Polygon", "coordinates": [_ring(origin, _rect(bx + 10, by + 20, 40, 12), cw)]},
             {"name": "skybridge", "z_min_m": 20.0, "z_max_m": 26.0})
    return feats


def city(size_m: float = 1000.0, n_features: int = 60, seed: int = 1, origin: Origin = ORIGIN) -> dict:
    """A FeatureCollection of about ``n_features`` building features over a size_m × size_m city centred on the
    origin; none within ``PLAZA_M`` of (±size/2, 0)."""
    rng = np.random.default_rng(seed)
    half = size_m / 2
    cells = [(x, y) for x in np.arange(-half, half - BLOCK_M + 1e-9, PITCH_M)
             for y in np.arange(-half, half - BLOCK_M + 1e-9, PITCH_M)]
    rng.shuffle(cells)
    kinds = ["terrace", "annex", "split", "courtyard", "L", "bridge"]
    feats: list[dict] = []
    for bx, by in cells:
        if len(feats) >= n_features:
            break
        centre = np.array([bx + BLOCK_M / 2, by + BLOCK_M / 2])
        if min(np.hypot(*(centre - [sx, 0.0])) for sx in (-half, half)) < PLAZA_M + BLOCK_M * 0.71:
            continue
        kind = kinds[int(rng.choice(len(kinds), p=[0.3, 0.15, 0.1, 0.15, 0.2, 0.1]))]
        feats += _block_features(rng, origin, float(bx), float(by), kind, int(rng.integers(3, 6)))
    return {"type": "FeatureCollection", "name": f"city-{size_m:g}m-seed{seed}",
            "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}},
            "features": feats[:n_features]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--size-m", type=float, default=1000.0)
    ap.add_argument("--features", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    doc = city(a.size_m, a.features, a.seed)
    Path(a.out).write_text(json.dumps(doc, indent=1))
    print(f"{a.out}: {len(doc['features'])} features over {a.size_m:g} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
