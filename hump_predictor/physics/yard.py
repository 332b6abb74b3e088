"""The yard as a route tree: sections from the hump crest to every classification track.

A yard is a tree of sections.  The root starts at the release point (the crest); a section
whose children part is followed by a switch; each leaf is a classification track.  Routes
share the sections they have in common (the crest, the master retarder, the first switch
zone), and a cut's route runs from the root to its track's leaf.

Every section has a length [m], a gradient [‰] and a surveyed extra resistance [‰] (switch
frogs and points, check rails).  Curves add their resistance by the 1520 mm formula of the
Russian Railways' traction calculation rules (*Правила тяговых расчётов для поездной
работы*, 2016):

    w_r = 700 / R   [‰, R in m]

over the length of the curve, for a cut shorter than the curve (a single wagon or a short
cut on the yard's curves).  A route's sections are cut at every curve end, so the
resistance acts exactly where the curve lies.

Report points (retarders, switches, detectors, the track's clearance point, markers) lie on a
section, at a distance from its start.  The coupling point of a cut is not a fixed point:
it is the clearance point plus the track's free length, less a safety margin, and
:meth:`Route.profile` inserts it per cut.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hump_predictor.checks import InputError, finite, in_range, permille, read_yaml
from hump_predictor.physics.profile import (
    EXTRA_RESISTANCE_LIMIT_PERMILLE,
    GRADIENT_LIMIT_PERMILLE,
    MAX_SECTION_LENGTH_M,
    Chainage,
    Profile,
    Section,
)

#: Curve resistance constant of the 1520 mm rules, w_r = CURVE_CONSTANT_M / R [‰].
CURVE_CONSTANT_M = 700.0
#: The sharpest curve accepted [m]: yard switches and curves are 180 m or wider.
MIN_CURVE_RADIUS_M = 100.0
#: Two report points closer than this [m] on one route are one point surveyed twice.
MIN_POINT_SPACING_M = 0.5
COUPLING_POINT = "coupling_point"


def curve_resistance_permille(radius_m: float) -> float:
    """Specific curve resistance of a cut in a curve [‰].

    Parameters
    ----------
    radius_m : float
        Curve radius [m], at least :data:`MIN_CURVE_RADIUS_M`.

    Returns
    -------
    float
        ``700 / R`` [‰] (1520 mm traction calculation rules, for a cut shorter than the curve).
    """
    return CURVE_CONSTANT_M / radius_m


class PointKind(enum.Enum):
    """What a report point is."""

    RETARDER = "retarder"
    SWITCH = "switch"
    DETECTOR = "detector"
    CLEARANCE = "clearance"
    MARKER = "marker"  # a named chainage that is only reported


class BrakingPosition(enum.Enum):
    """The three braking positions of a 1520 mm hump: master, group and track retarders."""

    MASTER = "master"
    GROUP = "group"
    TRACK = "track"


@dataclass(frozen=True)
class Curve:
    """A curve on a section.

    Attributes
    ----------
    radius_m : float
        Radius [m].
    length_m : float
        Length along the track [m].
    at_m : float
        Start of the curve, from the start of its section [m].
    """

    radius_m: float
    length_m: float
    at_m: float = 0.0

    @property
    def resistance_permille(self) -> float:
        """Its extra resistance while the cut is in it [‰]."""
        return curve_resistance_permille(self.radius_m)


@dataclass(frozen=True)
class Point:
    """A report point on a section.

    Attributes
    ----------
    name : str
        Unique in the yard.
    kind : PointKind
    at_m : float
        Distance from the start of its section [m].
    position : BrakingPosition or None
        For a retarder: which braking position it is.
    """

    name: str
    kind: PointKind
    at_m: float
    position: BrakingPosition | None = None


@dataclass(frozen=True)
class YardSection:
    """One section of the tree.

    Attributes
    ----------
    name : str
        Unique in the yard.
    parent : str or None
        The section it follows; None for the root, which starts at the release point.
    length_m : float
        [m], > 0.
    gradient_permille : float
        [‰], positive downhill.
    extra_resistance_permille : float
        Surveyed switch resistance on this section [‰], >= 0; curves come on top.
    curves : tuple of Curve
    points : tuple of Point
        In increasing ``at_m``.
    track : str or None
        The classification track a leaf is; None for an inner section.
    switch : str or None
        The name of the switch at the end of a section whose children part.
    """

    name: str
    parent: str | None
    length_m: float
    gradient_permille: float
    extra_resistance_permille: float = 0.0
    curves: tuple[Curve, ...] = ()
    points: tuple[Point, ...] = ()
    track: str | None = None
    switch: str | None = None


@dataclass(frozen=True)
class RoutePoint:
    """A report point on a route, at its chainage.

    Attributes
    ----------
    name : str
    kind : PointKind
    chainage_m : float
        From the release point [m].
    section : str
        The section it lies on.
    position : BrakingPosition or None
        For a retarder.
    """

    name: str
    kind: PointKind
    chainage_m: float
    section: str
    position: BrakingPosition | None = None


@dataclass(frozen=True)
class Route:
    """The route of one classification track: from the release point to the track's end.

    Attributes
    ----------
    track : str
    sections : tuple of str
        Section names, root first.
    pieces : tuple of Section
        The route's constant-gradient pieces, cut at every section and curve end; each
        piece's extra resistance includes its curves' [‰].
    points : tuple of RoutePoint
        The fixed report points, in chainage order.
    clearance_m : float
        Chainage of the track's clearance point [m]: where the track's standing wagons
        may begin.
    length_m : float
        Chainage of the track's end [m].
    """

    track: str
    sections: tuple[str, ...]
    pieces: tuple[Section, ...]
    points: tuple[RoutePoint, ...]
    clearance_m: float
    length_m: float

    @property
    def retarders(self) -> tuple[RoutePoint, ...]:
        """The retarders on the route, in route order."""
        return tuple(p for p in self.points if p.kind is PointKind.RETARDER)

    @property
    def switches(self) -> tuple[RoutePoint, ...]:
        """The switches the route passes, in route order."""
        return tuple(p for p in self.points if p.kind is PointKind.SWITCH)

    def point(self, name: str) -> RoutePoint:
        """The report point ``name`` of this route (KeyError if it is not on it)."""
        for p in self.points:
            if p.name == name:
                return p
        raise KeyError(name)

    def coupling_chainage_m(self, free_length_m: float, margin_m: float) -> float:
        """Where a cut couples on this track [m from the release point].

        Parameters
        ----------
        free_length_m : float
            Free length of the track, from its clearance point to the last standing
            wagon [m], >= 0.
        margin_m : float
            Safety margin short of the last standing wagon [m], >= 0.

        Returns
        -------
        float
            ``clearance_m + free_length_m - margin_m``, kept between the last fixed point
            beyond the clearance point (plus :data:`MIN_POINT_SPACING_M`) and the track's end.
        """
        last_fixed = max(p.chainage_m for p in self.points)
        low = max(self.clearance_m, last_fixed) + MIN_POINT_SPACING_M
        target = self.clearance_m + free_length_m - margin_m
        return min(max(target, low), self.length_m)

    def profile(self, coupling_chainage_m: float | None = None) -> Profile:
        """The route as a :class:`Profile`: its pieces and report chainages.

        Parameters
        ----------
        coupling_chainage_m : float, optional
            Chainage of the coupling point [m] (see :meth:`coupling_chainage_m`); reported
            last, as ``coupling_point``.  None reports the fixed points only.
        """
        chainages = [Chainage(p.name, p.chainage_m) for p in self.points]
        if coupling_chainage_m is not None:
            chainages.append(Chainage(COUPLING_POINT, coupling_chainage_m))
        return Profile(self.pieces, tuple(chainages))


@dataclass(frozen=True)
class Yard:
    """A validated route tree.

    Attributes
    ----------
    name : str
    sections : tuple of YardSection
        Parents before children.
    """

    name: str
    sections: tuple[YardSection, ...]
    # each track's compiled route, filled as asked for (not part of the yard's value)
    _routes: dict[str, Route] = field(
        default_factory=dict, init=False, repr=False, compare=False, hash=False
    )

    @property
    def tracks(self) -> tuple[str, ...]:
        """The classification tracks, in file order."""
        return tuple(s.track for s in self.sections if s.track is not None)

    def route(self, track: str) -> Route:
        """The route to ``track`` (an InputError naming the known tracks if there is none);
        compiled once per track (routes are immutable)."""
        found = self._routes.get(track)
        if found is None:
            by_track = {s.track: s for s in self.sections if s.track is not None}
            if track not in by_track:
                raise InputError("destination_track", track, "-", f"one of {list(self.tracks)}")
            found = self._routes[track] = _route(self, by_track[track])
        return found

    def parting_switch(self, track_a: str, track_b: str) -> RoutePoint | None:
        """The switch where the routes to two tracks part; None for the same track.

        Parameters
        ----------
        track_a, track_b : str
            Two classification tracks of the yard.
        """
        if track_a == track_b:
            return None
        a, b = self.route(track_a), self.route(track_b)
        common = [x for x, y in zip(a.sections, b.sections, strict=False) if x == y]
        last = self._section(common[-1])
        return next(p for p in a.switches if p.name == last.switch)

    def _section(self, name: str) -> YardSection:
        return next(s for s in self.sections if s.name == name)

    @classmethod
    def from_file(cls, path: str | Path) -> Yard:
        """Read and validate a yard YAML file (see the README's yard file section)."""
        data = read_yaml("yard.file", path)
        if not isinstance(data, Mapping) or not isinstance(data.get("yard"), Mapping):
            raise InputError("yard.file", str(path), "file", "a mapping with a 'yard' key")
        return cls.from_mapping(data["yard"])

    @classmethod
    def from_mapping(cls, data: Mapping[str, object]) -> Yard:
        """Validate a yard given as a mapping (the ``yard:`` part of a yard file) as a whole.

        Raises InputError naming the element, the value and the unit of the first problem:
        a cycle, a section with no (or an unknown) parent, a leaf without a track, a negative
        length, a gradient given as a ratio, a point beyond its section, a switch missing
        where routes part, duplicate names.
        """
        _only(data, "yard", {"name", "sections"})
        name = str(data.get("name", "yard"))
        raw = data.get("sections")
        if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
            raise InputError("yard.sections", raw, "-", "a non-empty list of sections")
        sections = [_section(i, s) for i, s in enumerate(raw)]
        return cls(name, _ordered(sections))


def _route(yard: Yard, leaf: YardSection) -> Route:
    """The route from the root to ``leaf``, compiled into pieces and points."""
    by_name = {s.name: s for s in yard.sections}
    chain = [leaf]
    while chain[-1].parent is not None:
        chain.append(by_name[chain[-1].parent])
    chain.reverse()
    pieces: list[Section] = []
    points: list[RoutePoint] = []
    start_m = 0.0
    clearance_m = None
    for s in chain:
        pieces.extend(_pieces(s))
        for p in s.points:
            points.append(RoutePoint(p.name, p.kind, start_m + p.at_m, s.name, p.position))
            if p.kind is PointKind.CLEARANCE:
                clearance_m = start_m + p.at_m
        if s.switch is not None and s is not leaf:
            points.append(RoutePoint(s.switch, PointKind.SWITCH, start_m + s.length_m, s.name))
        start_m += s.length_m
    points.sort(key=lambda p: p.chainage_m)
    for a, b in itertools.pairwise(points):
        if b.chainage_m - a.chainage_m < MIN_POINT_SPACING_M:
            raise InputError(
                f"yard: points {a.name} and {b.name} on the route to track {leaf.track}",
                (a.chainage_m, b.chainage_m),
                "m",
                f"report points at least {MIN_POINT_SPACING_M:g} m apart",
            )
    assert clearance_m is not None and leaf.track is not None  # checked in _ordered
    return Route(
        leaf.track,
        tuple(s.name for s in chain),
        tuple(pieces),
        tuple(points),
        clearance_m,
        start_m,
    )


def _pieces(s: YardSection) -> list[Section]:
    """A section cut at its curve ends, each piece with its own extra resistance [‰]."""
    cuts = sorted(
        {0.0, s.length_m, *(c.at_m for c in s.curves), *(c.at_m + c.length_m for c in s.curves)}
    )
    out = []
    for a, b in itertools.pairwise(cuts):
        curve = sum(
            c.resistance_permille for c in s.curves if c.at_m <= a and b <= c.at_m + c.length_m
        )
        out.append(Section(b - a, s.gradient_permille, s.extra_resistance_permille + curve))
    return out


def _only(data: object, where: str, allowed: set[str]) -> None:
    if not isinstance(data, Mapping):
        raise InputError(where, data, "-", "a mapping")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise InputError(where, unknown, "-", f"only the keys {sorted(allowed)}")


_SECTION_KEYS = {
    "name",
    "parent",
    "length_m",
    "gradient_permille",
    "extra_resistance_permille",
    "curves",
    "points",
    "track",
    "switch",
}


def _section(index: int, data: object) -> YardSection:
    where = f"yard.sections[{index}]"
    _only(data, where, _SECTION_KEYS)
    assert isinstance(data, Mapping)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}.name", name, "-", "a non-empty section name")
    where = f"section {name}"
    parent = data.get("parent")
    if parent is not None and not isinstance(parent, str):
        raise InputError(f"{where}.parent", parent, "-", "a section name, or null for the root")
    length = in_range(
        f"{where}.length_m",
        finite(f"{where}.length_m", data.get("length_m"), "m"),
        "m",
        0.0,
        MAX_SECTION_LENGTH_M,
        low_open=True,
    )
    gradient = permille(
        f"{where}.gradient_permille",
        finite(f"{where}.gradient_permille", data.get("gradient_permille"), "permille"),
        -GRADIENT_LIMIT_PERMILLE,
        GRADIENT_LIMIT_PERMILLE,
    )
    extra = permille(
        f"{where}.extra_resistance_permille",
        finite(
            f"{where}.extra_resistance_permille",
            data.get("extra_resistance_permille", 0.0),
            "permille",
        ),
        0.0,
        EXTRA_RESISTANCE_LIMIT_PERMILLE,
    )
    curves = tuple(
        _curve(f"{where}.curves[{i}]", c, length)
        for i, c in enumerate(_list(data, "curves", where))
    )
    points = tuple(
        sorted(
            (
                _point(f"{where}.points[{i}]", p, length)
                for i, p in enumerate(_list(data, "points", where))
            ),
            key=lambda p: p.at_m,
        )
    )
    track, switch = data.get("track"), data.get("switch")
    for key, value in (("track", track), ("switch", switch)):
        if value is not None and (not isinstance(value, str) or not value.strip()):
            raise InputError(f"{where}.{key}", value, "-", "a non-empty name, or absent")
    return YardSection(
        name,
        parent,
        length,
        gradient,
        extra,
        curves,
        points,
        None if track is None else str(track),
        None if switch is None else str(switch),
    )


def _list(data: Mapping[str, object], key: str, where: str) -> list[object]:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise InputError(f"{where}.{key}", value, "-", "a list")
    return value


def _curve(where: str, data: object, section_length_m: float) -> Curve:
    _only(data, where, {"radius_m", "length_m", "at_m"})
    assert isinstance(data, Mapping)
    radius = in_range(
        f"{where}.radius_m",
        finite(f"{where}.radius_m", data.get("radius_m"), "m"),
        "m",
        MIN_CURVE_RADIUS_M,
        100_000.0,
    )
    at = in_range(
        f"{where}.at_m",
        finite(f"{where}.at_m", data.get("at_m", 0.0), "m"),
        "m",
        0.0,
        section_length_m,
    )
    length = in_range(
        f"{where}.length_m",
        finite(f"{where}.length_m", data.get("length_m"), "m"),
        "m",
        0.0,
        section_length_m - at,
        low_open=True,
    )
    return Curve(radius, length, at)


def _point(where: str, data: object, section_length_m: float) -> Point:
    _only(data, where, {"name", "kind", "at_m", "position"})
    assert isinstance(data, Mapping)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}.name", name, "-", "a non-empty point name")
    kinds = [k.value for k in PointKind if k is not PointKind.SWITCH]
    kind = data.get("kind")
    if kind not in kinds:
        raise InputError(
            f"point {name}.kind",
            kind,
            "-",
            f"one of {kinds} (switches are named by the section they end)",
        )
    at = in_range(
        f"point {name}.at_m",
        finite(f"point {name}.at_m", data.get("at_m"), "m"),
        "m",
        0.0,
        section_length_m,
    )
    position = data.get("position")
    if kind == PointKind.RETARDER.value:
        positions = [p.value for p in BrakingPosition]
        if position not in positions:
            raise InputError(f"point {name}.position", position, "-", f"one of {positions}")
        return Point(name, PointKind.RETARDER, at, BrakingPosition(position))
    if position is not None:
        raise InputError(
            f"point {name}.position", position, "-", "no position: only a retarder has one"
        )
    return Point(name, PointKind(kind), at)


def _ordered(sections: list[YardSection]) -> tuple[YardSection, ...]:
    """The sections, parents first, after the checks that need the whole tree."""
    by_name: dict[str, YardSection] = {}
    for s in sections:
        if s.name in by_name:
            raise InputError(f"section {s.name}.name", s.name, "-", "a name used once")
        by_name[s.name] = s
    roots = [s.name for s in sections if s.parent is None]
    if len(roots) != 1:
        raise InputError(
            "yard.sections",
            roots,
            "-",
            "exactly one root section (parent: null), the one that starts at the release point",
        )
    for s in sections:
        if s.parent is not None and s.parent not in by_name:
            raise InputError(
                f"section {s.name}.parent", s.parent, "-", f"one of the sections {sorted(by_name)}"
            )
    children: dict[str, list[str]] = {s.name: [] for s in sections}
    for s in sections:
        if s.parent is not None:
            children[s.parent].append(s.name)
    order: list[YardSection] = []
    todo = [roots[0]]
    while todo:
        current = by_name[todo.pop(0)]
        order.append(current)
        todo.extend(children[current.name])
    unreached = [s.name for s in sections if s not in order]
    if unreached:  # every section has a known parent, so these hang on a cycle
        raise InputError(
            "yard.sections",
            unreached,
            "-",
            "a tree: these sections form a cycle of parents that never reaches the root",
        )
    names: dict[str, str] = {}
    for s in order:
        owned = [p.name for p in s.points] + ([s.switch] if s.switch else [])
        for n in owned:
            if n in names or n in by_name:
                raise InputError(
                    f"section {s.name}: point {n}",
                    n,
                    "-",
                    "a point name used once in the yard, and not a section name",
                )
            names[n] = s.name
        kids = children[s.name]
        if not kids and s.track is None:
            raise InputError(
                f"section {s.name}.track",
                None,
                "-",
                "a track name: a section without children is a classification track",
            )
        if kids and s.track is not None:
            raise InputError(
                f"section {s.name}.track", s.track, "-", f"no track: sections {kids} follow it"
            )
        if len(kids) > 1 and s.switch is None:
            raise InputError(
                f"section {s.name}.switch",
                None,
                "-",
                f"a switch name: routes to {kids} part at its end",
            )
        if len(kids) <= 1 and s.switch is not None:
            raise InputError(
                f"section {s.name}.switch",
                s.switch,
                "-",
                "no switch: routes part only where a section has two or more children",
            )
    tracks = [s.track for s in order if s.track is not None]
    if len(set(tracks)) != len(tracks):
        raise InputError("yard.sections.track", tracks, "-", "each track name once")
    for s in order:
        if s.track is not None:
            clearances = [p for p in _ancestry(s, by_name) if p.kind is PointKind.CLEARANCE]
            if len(clearances) != 1:
                raise InputError(
                    f"track {s.track}: clearance points",
                    [p.name for p in clearances],
                    "-",
                    "exactly one clearance point on the route",
                )
    return tuple(order)


def _ancestry(leaf: YardSection, by_name: Mapping[str, YardSection]) -> list[Point]:
    points: list[Point] = []
    s: YardSection | None = leaf
    while s is not None:
        points.extend(s.points)
        s = by_name[s.parent] if s.parent is not None else None
    return points
