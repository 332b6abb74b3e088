"""The yard drawn to scale: each section as a polyline in chainage [m] and lane [-].

x is the chainage from the release point [m], to scale; y is a lane number, one per
classification track (in the tree's order), a section lying midway between the lanes of its
tracks.  A section that follows a switch leaves its parent's lane over its first
:data:`DIVERGE_M` metres, so the drawing shows where routes part.
"""

from __future__ import annotations

from typing import Any

from hump_predictor.physics.yard import Yard, YardSection

DIVERGE_M = 40.0
"""Length over which a section after a switch moves to its own lane [m] (at most a third of
the section)."""


def _start_chainages(yard: Yard) -> dict[str, float]:
    start: dict[str, float] = {}
    by_name = {s.name: s for s in yard.sections}
    for s in yard.sections:  # parents come before children
        start[s.name] = 0.0 if s.parent is None else start[s.parent] + by_name[s.parent].length_m
    return start


def _lanes(yard: Yard) -> dict[str, float]:
    children: dict[str, list[YardSection]] = {s.name: [] for s in yard.sections}
    for s in yard.sections:
        if s.parent is not None:
            children[s.parent].append(s)
    lane: dict[str, float] = {}
    next_lane = [0.0]

    def visit(s: YardSection) -> float:
        kids = children[s.name]
        if not kids:
            lane[s.name] = next_lane[0]
            next_lane[0] += 1.0
        else:
            ys = [visit(k) for k in kids]
            lane[s.name] = (min(ys) + max(ys)) / 2.0
        return lane[s.name]

    for root in (s for s in yard.sections if s.parent is None):
        visit(root)
    return lane


def yard_layout(yard: Yard) -> dict[str, Any]:
    """The drawing of ``yard`` as plain data for the page (JSON).

    Returns
    -------
    dict
        ``name``; ``sections``: one dict each with ``name``, ``parent``, ``track`` (or None),
        ``switch`` (or None), ``polyline`` (``[[x_m, lane], ...]``, x [m from the release
        point]), ``start_m`` and ``end_m`` [m]; ``points``: ``name``, ``kind``,
        ``position`` (braking position or None), ``chainage_m`` [m], ``section``;
        ``routes``: track -> the section names from the root; ``tracks``: track ->
        ``clearance_m`` and ``end_m`` [m from the release point] and ``lane``;
        ``lanes``: the number of lanes [-]; ``length_m``: the longest route [m].
    """
    start = _start_chainages(yard)
    lane = _lanes(yard)
    sections = []
    points = []
    for s in yard.sections:
        x0, x1 = start[s.name], start[s.name] + s.length_m
        y = lane[s.name]
        if s.parent is None or lane[s.parent] == y:
            polyline = [[x0, y], [x1, y]]
        else:
            bend = x0 + min(DIVERGE_M, s.length_m / 3.0)
            polyline = [[x0, lane[s.parent]], [bend, y], [x1, y]]
        sections.append(
            {
                "name": s.name,
                "parent": s.parent,
                "track": s.track,
                "switch": s.switch,
                "polyline": polyline,
                "start_m": x0,
                "end_m": x1,
            }
        )
        for p in s.points:
            points.append(
                {
                    "name": p.name,
                    "kind": p.kind.value,
                    "position": None if p.position is None else p.position.value,
                    "chainage_m": x0 + p.at_m,
                    "section": s.name,
                }
            )
    routes: dict[str, list[str]] = {}
    tracks: dict[str, dict[str, float]] = {}
    for track in yard.tracks:
        route = yard.route(track)
        routes[track] = list(route.sections)
        leaf = route.sections[-1]
        tracks[track] = {
            "clearance_m": route.clearance_m,
            "end_m": route.length_m,
            "lane": lane[leaf],
        }
    return {
        "name": yard.name,
        "sections": sections,
        "points": points,
        "routes": routes,
        "tracks": tracks,
        "lanes": int(max(lane.values()) + 1),
        "length_m": max(t["end_m"] for t in tracks.values()),
    }
