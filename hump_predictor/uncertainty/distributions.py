"""Input distributions of the Monte Carlo ensemble.

Every distribution is in the unit of the field it is attached to (the field
name says it: ``resistance_permille`` is in per mille, ``mass_kg`` in kg).
Each one knows its support, so a specification whose draws could leave a
field's physical range is refused when it is built, not halfway through a run.
Unbounded families are judged by their 1e-9 and 1 - 1e-9 quantiles.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import special, stats

from hump_predictor.checks import InputError, finite, in_range
from hump_predictor.physics.arrays import FloatArray

TAIL = 1e-9  # probability [-] beyond the support quoted for an unbounded family


class Distribution:
    """Base class: ``sample``, ``support``, ``mean`` and ``std`` in the field's unit.

    Every value, bound and moment is in the unit of the field the distribution is
    attached to; probabilities are in [-].
    """

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        """Draw ``n`` values from ``rng``, shape (n,), in the field's unit."""
        raise NotImplementedError

    def support(self) -> tuple[float, float]:
        """Smallest and largest value a draw can take (or its 1e-9 tail quantiles)."""
        raise NotImplementedError

    def ppf(self, u: FloatArray) -> FloatArray:
        """Quantile function: the values at probabilities ``u`` [-] in (0, 1), same shape."""
        raise InputError(
            "distribution",
            describe(self),
            "-",
            "a family with a quantile function for Latin hypercube sampling",
        )

    @property
    def mean(self) -> float:
        """Expected value, in the field's unit."""
        raise NotImplementedError

    @property
    def std(self) -> float:
        """Standard deviation, in the field's unit."""
        raise NotImplementedError


@dataclass(frozen=True)
class Fixed(Distribution):
    """Always ``value``.

    Parameters
    ----------
    value : float
        The value, in the field's unit.
    """

    value: float

    def __post_init__(self) -> None:
        finite("fixed.value", self.value, "field unit")

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return np.full(n, float(self.value))

    def ppf(self, u: FloatArray) -> FloatArray:
        return np.full(np.shape(u), float(self.value))

    def support(self) -> tuple[float, float]:
        return (self.value, self.value)

    @property
    def mean(self) -> float:
        return float(self.value)

    @property
    def std(self) -> float:
        return 0.0


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on [low, high].

    Parameters
    ----------
    low, high : float
        Bounds, in the field's unit, low < high.
    """

    low: float
    high: float

    def __post_init__(self) -> None:
        finite("uniform.low", self.low, "field unit")
        in_range("uniform.high", self.high, "field unit", self.low, None, low_open=True)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return rng.uniform(self.low, self.high, n)

    def ppf(self, u: FloatArray) -> FloatArray:
        return self.low + np.asarray(u) * (self.high - self.low)

    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    @property
    def mean(self) -> float:
        return 0.5 * (self.low + self.high)

    @property
    def std(self) -> float:
        return float((self.high - self.low) / np.sqrt(12.0))


@dataclass(frozen=True)
class Triangular(Distribution):
    """Triangular with lower limit ``low``, peak ``mode`` and upper limit ``high``.

    Parameters
    ----------
    low, mode, high : float
        In the field's unit, low <= mode <= high and low < high.
    """

    low: float
    mode: float
    high: float

    def __post_init__(self) -> None:
        finite("triangular.low", self.low, "field unit")
        in_range("triangular.mode", self.mode, "field unit", self.low, self.high)
        in_range("triangular.high", self.high, "field unit", self.low, None, low_open=True)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return rng.triangular(self.low, self.mode, self.high, n)

    def ppf(self, u: FloatArray) -> FloatArray:
        a, c, b = self.low, self.mode, self.high
        u = np.asarray(u)
        split = (c - a) / (b - a)
        return np.where(
            u < split, a + np.sqrt(u * (b - a) * (c - a)), b - np.sqrt((1 - u) * (b - a) * (b - c))
        )

    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    @property
    def mean(self) -> float:
        return (self.low + self.mode + self.high) / 3.0

    @property
    def std(self) -> float:
        a, c, b = self.low, self.mode, self.high
        return float(np.sqrt((a * a + b * b + c * c - a * b - a * c - b * c) / 18.0))


@dataclass(frozen=True)
class _ByMoments(Distribution):
    """A family given by its own mean ``mu`` and standard deviation ``sigma``.

    Parameters
    ----------
    mu, sigma : float
        Mean and standard deviation, in the field's unit (``mean`` and ``std`` in YAML).
    """

    mu: float
    sigma: float

    @property
    def mean(self) -> float:
        return float(self.mu)

    @property
    def std(self) -> float:
        return float(self.sigma)


@dataclass(frozen=True)
class Normal(_ByMoments):
    """Normal with ``mean`` and standard deviation ``std`` (>= 0)."""

    def __post_init__(self) -> None:
        finite("normal.mean", self.mu, "field unit")
        in_range("normal.std", self.sigma, "field unit", 0.0)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return rng.normal(self.mu, self.sigma, n)

    def ppf(self, u: FloatArray) -> FloatArray:
        z: FloatArray = special.ndtri(np.asarray(u))
        return self.mu + self.sigma * z

    def support(self) -> tuple[float, float]:
        z: float = stats.norm.ppf(1 - TAIL)
        return (self.mu - z * self.sigma, self.mu + z * self.sigma)


@dataclass(frozen=True)
class TruncatedNormal(Distribution):
    """Normal(``mu``, ``sigma``) truncated to [low, high].

    Parameters
    ----------
    mu, sigma : float
        Mean and standard deviation (> 0) of the parent normal, in the field's unit.
    low, high : float
        Truncation bounds, in the field's unit, low < high.
    """

    mu: float
    sigma: float
    low: float
    high: float

    def __post_init__(self) -> None:
        finite("truncated_normal.mean", self.mu, "field unit")
        in_range("truncated_normal.std", self.sigma, "field unit", 0.0, None, low_open=True)
        finite("truncated_normal.low", self.low, "field unit")
        in_range("truncated_normal.high", self.high, "field unit", self.low, None, low_open=True)

    def _frozen(self) -> stats.rv_continuous:  # to mypy Any: scipy has no types
        a, b = (self.low - self.mu) / self.sigma, (self.high - self.mu) / self.sigma
        return stats.truncnorm(a, b, loc=self.mu, scale=self.sigma)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return self.ppf(rng.random(n))

    def ppf(self, u: FloatArray) -> FloatArray:
        # inverse CDF on the lower half-line, mirrored for an upper tail, stays accurate
        a, b = (self.low - self.mu) / self.sigma, (self.high - self.mu) / self.sigma
        sign = -1.0 if a > 0 else 1.0
        lo, hi = (-b, -a) if sign < 0 else (a, b)
        p_lo: float = special.ndtr(lo)
        p_hi: float = special.ndtr(hi)
        u = np.asarray(u)
        z: FloatArray = special.ndtri(p_lo + (u if sign > 0 else 1 - u) * (p_hi - p_lo))
        return np.clip(self.mu + sign * self.sigma * z, self.low, self.high)

    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    # cached: building scipy's frozen distribution costs ~2 ms, and a season's or the
    # fallback wind's distribution is asked for its moments at every release
    @cached_property
    def mean(self) -> float:
        return float(self._frozen().mean())

    @cached_property
    def std(self) -> float:
        return float(self._frozen().std())


@dataclass(frozen=True)
class LogNormal(_ByMoments):
    """Log-normal given by the ``mean`` and ``std`` of the variable itself (both > 0)."""

    def __post_init__(self) -> None:
        in_range("lognormal.mean", self.mu, "field unit", 0.0, None, low_open=True)
        in_range("lognormal.std", self.sigma, "field unit", 0.0, None, low_open=True)

    def _log_params(self) -> tuple[float, float]:
        s2 = np.log1p((self.sigma / self.mu) ** 2)
        return float(np.log(self.mu) - 0.5 * s2), float(np.sqrt(s2))

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        m, s = self._log_params()
        return rng.lognormal(m, s, n)

    def ppf(self, u: FloatArray) -> FloatArray:
        m, s = self._log_params()
        z: FloatArray = special.ndtri(np.asarray(u))
        return np.exp(m + s * z)

    def support(self) -> tuple[float, float]:
        m, s = self._log_params()
        z: float = stats.norm.ppf(1 - TAIL)
        return (float(np.exp(m - z * s)), float(np.exp(m + z * s)))


@dataclass(frozen=True)
class Gamma(_ByMoments):
    """Gamma given by its ``mean`` and ``std`` (both > 0): shape (mean/std)^2."""

    def __post_init__(self) -> None:
        in_range("gamma.mean", self.mu, "field unit", 0.0, None, low_open=True)
        in_range("gamma.std", self.sigma, "field unit", 0.0, None, low_open=True)

    @property
    def shape(self) -> float:
        """Shape parameter k [-]."""
        return (self.mu / self.sigma) ** 2

    @property
    def scale(self) -> float:
        """Scale parameter theta, in the field's unit."""
        return self.sigma**2 / self.mu

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return rng.gamma(self.shape, self.scale, n)

    def ppf(self, u: FloatArray) -> FloatArray:
        values: FloatArray = stats.gamma(self.shape, scale=self.scale).ppf(np.asarray(u))
        return values

    def support(self) -> tuple[float, float]:
        # scipy.stats.gamma's ppf, its arithmetic (gammaincinv * scale + loc), without
        # freezing a distribution (a millisecond per release)
        return (0.0, float(special.gammaincinv(self.shape, 1 - TAIL) * self.scale + 0.0))


@dataclass(frozen=True)
class Empirical(Distribution):
    """Resampling, with replacement, of observed ``values``.

    Parameters
    ----------
    values : tuple of float
        At least two observations, in the field's unit.
    """

    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.values) < 2:
            raise InputError(
                "empirical.values", list(self.values), "field unit", "at least two observations"
            )
        for i, value in enumerate(self.values):
            finite(f"empirical.values[{i}]", value, "field unit")

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        return rng.choice(np.asarray(self.values, dtype=float), size=n, replace=True)

    def ppf(self, u: FloatArray) -> FloatArray:
        return np.quantile(np.asarray(self.values, dtype=np.float64), np.asarray(u))

    def support(self) -> tuple[float, float]:
        return (float(min(self.values)), float(max(self.values)))

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def std(self) -> float:
        return float(np.std(self.values))


@dataclass(frozen=True)
class Mixture(Distribution):
    """A draw from component i with probability ``weights[i]``.

    Parameters
    ----------
    components : tuple of Distribution
        In the field's unit.
    weights : tuple of float
        One probability [-] per component, summing to 1.
    """

    components: tuple[Distribution, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.components or len(self.components) != len(self.weights):
            raise InputError(
                "mixture.weights",
                list(self.weights),
                "-",
                f"one weight per component ({len(self.components)})",
            )
        for i, weight in enumerate(self.weights):
            in_range(f"mixture.weights[{i}]", weight, "-", 0.0, 1.0)
        in_range("sum(mixture.weights)", sum(self.weights), "-", 1.0 - 1e-9, 1.0 + 1e-9)

    def sample(self, rng: np.random.Generator, n: int) -> FloatArray:
        choice = rng.choice(
            len(self.components), size=n, p=np.asarray(self.weights) / sum(self.weights)
        )
        out = np.empty(n)
        for i, component in enumerate(self.components):
            picked = choice == i
            out[picked] = component.sample(rng, int(picked.sum()))
        return out

    def support(self) -> tuple[float, float]:
        lows, highs = zip(*(c.support() for c in self.components), strict=True)
        return (min(lows), max(highs))

    @property
    def mean(self) -> float:
        return float(sum(w * c.mean for w, c in zip(self.weights, self.components, strict=True)))

    @property
    def std(self) -> float:
        second = sum(
            w * (c.std**2 + c.mean**2) for w, c in zip(self.weights, self.components, strict=True)
        )
        return float(np.sqrt(max(second - self.mean**2, 0.0)))


def check_support(field: str, dist: Distribution, unit: str, low: float, high: float) -> None:
    """Refuse a distribution whose draws could leave the field's range [low, high].

    Parameters
    ----------
    field : str
        The field, named in the error.
    dist : Distribution
        Its distribution, in ``unit``.
    unit : str
        The field's unit.
    low, high : float
        The field's physical range, in ``unit``.
    """
    lo, hi = dist.support()
    if lo < low or hi > high:
        raise InputError(
            field,
            describe(dist),
            unit,
            f"draws within [{low:g}, {high:g}] {unit}; this one reaches [{lo:.4g}, {hi:.4g}]"
            " (use a bounded family: uniform, triangular, truncated_normal, gamma)",
        )


def describe(dist: Distribution) -> str:
    """A short text such as ``triangular(1.8, 2.5, 4.2)``."""
    if isinstance(dist, Empirical):
        return f"empirical({len(dist.values)} values)"
    if isinstance(dist, Mixture):
        return (
            "mixture("
            + ", ".join(
                f"{w:g}*{describe(c)}" for c, w in zip(dist.components, dist.weights, strict=True)
            )
            + ")"
        )
    name = _NAMES[type(dist)]
    return f"{name}(" + ", ".join(f"{v:g}" for v in dist.__dict__.values()) + ")"


_NAMES: dict[type[Distribution], str] = {
    Fixed: "fixed",
    Uniform: "uniform",
    Triangular: "triangular",
    Normal: "normal",
    TruncatedNormal: "truncated_normal",
    LogNormal: "lognormal",
    Gamma: "gamma",
    Empirical: "empirical",
    Mixture: "mixture",
}
# kind -> (constructor, its keys in positional order)
_KEYS: dict[str, tuple[Callable[..., Distribution], tuple[str, ...]]] = {
    "fixed": (Fixed, ("value",)),
    "uniform": (Uniform, ("low", "high")),
    "triangular": (Triangular, ("low", "mode", "high")),
    "normal": (Normal, ("mean", "std")),
    "truncated_normal": (TruncatedNormal, ("mean", "std", "low", "high")),
    "lognormal": (LogNormal, ("mean", "std")),
    "gamma": (Gamma, ("mean", "std")),
}


def from_mapping(field: str, data: object) -> Distribution:
    """Build a distribution from YAML: a number (fixed), or a mapping with ``kind``.

    Examples: ``{kind: triangular, low: 1.8, mode: 2.5, high: 4.2}``,
    ``{kind: gamma, mean: 1.54, std: 0.59}``, ``{kind: empirical, values: [...]}``,
    ``{kind: mixture, components: [...], weights: [...]}``.

    Parameters
    ----------
    field : str
        The field the distribution is for, named in errors.
    data : object
        The YAML value, unchecked; numbers in the field's unit, weights in [-].

    Returns
    -------
    Distribution
        The validated distribution.
    """
    if isinstance(data, int | float) and not isinstance(data, bool):
        return Fixed(float(data))
    if not isinstance(data, Mapping) or "kind" not in data:
        raise InputError(field, data, "-", "a number or a mapping with a 'kind'")
    kind = data["kind"]
    if kind == "empirical":
        values = _sequence(field, data.get("values"))
        return Empirical(
            tuple(finite(f"empirical.values[{i}]", v, "field unit") for i, v in enumerate(values))
        )
    if kind == "mixture":
        parts = _sequence(field, data.get("components"))
        return Mixture(
            tuple(from_mapping(f"{field}.components[{i}]", p) for i, p in enumerate(parts)),
            tuple(
                finite(f"mixture.weights[{i}]", w, "-")
                for i, w in enumerate(_sequence(field, data.get("weights")))
            ),
        )
    if kind not in _KEYS:
        kinds = sorted([*_KEYS, "empirical", "mixture"])
        raise InputError(f"{field}.kind", kind, "-", f"one of {kinds}")
    cls, keys = _KEYS[kind]
    if set(data) - {"kind"} != set(keys):
        raise InputError(field, dict(data), "-", f"{kind} takes exactly the keys {list(keys)}")
    return cls(*(finite(f"{field}.{k}", data[k], "field unit") for k in keys))


def _sequence(field: str, value: object) -> Sequence[object]:
    """``value`` if it is a list or a tuple; an InputError on ``field`` otherwise."""
    if not isinstance(value, list | tuple):
        raise InputError(field, value, "-", "a list")
    return value
