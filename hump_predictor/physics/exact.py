"""Closed-form solutions of the force balance, used as test oracles.

On a section of constant gradient the balance ``v dv/ds = A - d q|q|`` with
``q = v - u_w`` is autonomous and separable, so with the antiderivatives

    F(q) = integral dq / (A - d q|q|)         (time)
    G(q) = integral q dq / (A - d q|q|)       (distance, less the wind part)

the time and distance from ``v0`` to ``v`` are ``t = F(q) - F(q0)`` and
``s = G(q) - G(q0) + u_w t``.  Given here for ``A > 0`` (gravity beats
resistance, every descending hump section) and ``d > 0``, on both sides of
``q = 0`` so that a tailwind faster than the cut is covered.  The zero-drag
limit is the paper's Eq. 5.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq


def eq5_speed(
    release_speed_mps: float,
    gradient_ratio: float,
    resistance_ratio: float,
    kappa: float,
    length_m: float,
    gravity_mps2: float = 9.81,
) -> float:
    """The paper's Eq. 5: end speed without drag [m/s].

    Parameters
    ----------
    release_speed_mps : float
        v0 [m/s].
    gradient_ratio, resistance_ratio : float
        i and f_eq as ratios [-] (18 permille = 0.018).
    kappa : float
        Rotating-mass coefficient [-].
    length_m : float
        Section length L [m].
    gravity_mps2 : float
        g [m/s^2].

    Returns
    -------
    float
        Speed at the section end v(L) = sqrt(v0^2 + 2 a L) [m/s], with the constant
        acceleration a = g (i - f_eq) / (1 + kappa) [m/s^2].
    """
    accel = gravity_mps2 * (gradient_ratio - resistance_ratio) / (1.0 + kappa)
    return math.sqrt(release_speed_mps**2 + 2.0 * accel * length_m)


def eq5_time(release_speed_mps: float, end_speed_mps: float, accel_mps2: float) -> float:
    """Travel time at constant acceleration, (v - v0) / a.

    Parameters
    ----------
    release_speed_mps, end_speed_mps : float
        Speeds v0 and v at the start and the end [m/s].
    accel_mps2 : float
        Constant acceleration a [m/s^2], non-zero.

    Returns
    -------
    float
        Time from v0 to v [s].
    """
    return (end_speed_mps - release_speed_mps) / accel_mps2


def _f(q: float, a: float, d: float) -> float:
    """F(q) [s]: relative speed ``q`` [m/s], ``a`` = A [m/s^2], ``d`` [1/m]."""
    root = math.sqrt(a * d)
    c = math.sqrt(a / d)
    if q >= 0.0:
        return math.atanh(q / c) / root if q < c else math.atanh(c / q) / root
    return math.atan(q / c) / root


def _g(q: float, a: float, d: float) -> float:
    """G(q) [m]: relative speed ``q`` [m/s], ``a`` = A [m/s^2], ``d`` [1/m]."""
    # normalised by A so that both branches are 0, and continuous, at q = 0
    if q >= 0.0:
        return -math.log(abs(1.0 - d * q * q / a)) / (2.0 * d)
    return math.log(1.0 + d * q * q / a) / (2.0 * d)


def section_time_distance(
    v0_mps: float, v_mps: float, a_static: float, drag: float, wind_mps: float
) -> tuple[float, float]:
    """Time [s] and distance [m] to go from ``v0_mps`` to ``v_mps`` on one section.

    Parameters
    ----------
    v0_mps, v_mps : float
        Start and end speed [m/s]; the motion must not cross the terminal
        relative speed sqrt(A / d).
    a_static : float
        A = g (i - f) / (1 + kappa) [m/s^2], > 0.
    drag : float
        d = rho C_D A / (2 m (1 + kappa)) [1/m], > 0.
    wind_mps : float
        Track-aligned wind [m/s], positive = tailwind.

    Returns
    -------
    time_s : float
        Time taken [s].
    distance_m : float
        Distance covered [m].
    """
    q0, q = v0_mps - wind_mps, v_mps - wind_mps
    t = _f(q, a_static, drag) - _f(q0, a_static, drag)
    s = _g(q, a_static, drag) - _g(q0, a_static, drag) + wind_mps * t
    return t, s


def section_speed(
    v0_mps: float, distance_m: float, a_static: float, drag: float, wind_mps: float
) -> tuple[float, float]:
    """Speed and time after ``distance_m`` on one section, by inverting s(v).

    Parameters
    ----------
    v0_mps : float
        Start speed [m/s].
    distance_m : float
        Distance along the section [m], > 0.
    a_static, drag, wind_mps : float
        A [m/s^2], d [1/m] and the wind [m/s], as in :func:`section_time_distance`.

    Returns
    -------
    speed_mps : float
        Speed after ``distance_m`` [m/s].
    time_s : float
        Time taken [s].
    """
    terminal = wind_mps + math.sqrt(a_static / drag)
    # v moves monotonically from v0 towards the terminal speed, never reaching it
    edge = terminal - 1e-12 * (terminal - v0_mps)

    def residual(v: float) -> float:
        return section_time_distance(v0_mps, v, a_static, drag, wind_mps)[1] - distance_m

    v: float = brentq(residual, v0_mps, edge, xtol=1e-14, rtol=1e-15)
    return v, section_time_distance(v0_mps, v, a_static, drag, wind_mps)[0]
