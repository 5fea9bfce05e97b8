"""System identification from test-cell logs: cleaning, first-order-plus-dead-time fits, Padé.

The reference methods of the identification lab, on plain arrays (times [s], temperatures
[K], speeds [rpm]):

* :func:`fill_dropouts`: optical speed samples recorded as ``inf`` (Appendix E removes them
  by writing 0, which reads as a stopped fan) filled by linear interpolation in time;
* :func:`refresh_samples`: the instants a multiplexed sample-and-hold reading was refreshed;
* :func:`fopdt_step` and :func:`fit_fopdt_two_point`: the first-order-plus-dead-time model
  and its two-point (28.3 % / 63.2 %) fit;
* :func:`pade`: the Padé approximant of the dead time ``exp(-theta s)``;
* :func:`transport_delay`: the time between an inlet's and an outlet's first rise
  (Section 2.5: about 165 s across the radiator);
* :func:`capacity_from_warmup`: the engine's heat capacity from a warm-up with the thermostat
  shut, eq. (2.1) with ``phi = 0``.
"""

import math

import numpy as np

__all__ = ["fill_dropouts", "refresh_samples", "fopdt_step", "fit_fopdt_two_point", "pade",
           "transport_delay", "capacity_from_warmup"]


def _series(t, x, name="x"):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.shape != x.shape or len(t) < 2:
        raise ValueError(f"t and {name} must be 1-D arrays of the same length >= 2; "
                         f"got shapes {t.shape} and {x.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must be finite and strictly increasing [s]")
    return t, x


def fill_dropouts(t, x):
    """Replace non-finite samples (sensor dropouts) by linear interpolation in time.

    Parameters
    ----------
    t : array_like
        Sample times [s], strictly increasing.
    x : array_like
        Samples; ``inf`` or ``nan`` where the sensor dropped out.

    Returns
    -------
    numpy.ndarray
        ``x`` with each dropout replaced by the straight line between its finite neighbours;
        dropouts before the first or after the last finite sample take that sample's value.

    Raises
    ------
    ValueError
        If no sample is finite.

    Examples
    --------
    >>> fill_dropouts([0, 1, 2, 3], [100.0, float("inf"), 300.0, float("inf")]).tolist()
    [100.0, 200.0, 300.0, 300.0]
    """
    t, x = _series(t, x)
    good = np.isfinite(x)
    if not good.any():
        raise ValueError("x has no finite sample to interpolate from")
    return np.interp(t, t[good], x[good])


def refresh_samples(t, x):
    """The samples at which a sample-and-hold reading was refreshed.

    A multiplexed channel repeats its last conversion until the multiplexer comes back to it;
    with any noise each new conversion differs from the held one, so a refresh is a change.

    Returns
    -------
    t_k, x_k : numpy.ndarray
        The first sample and every sample whose value differs from the one before.

    Examples
    --------
    >>> t_k, x_k = refresh_samples([0, 1, 2, 3, 4], [5.0, 5.0, 6.0, 6.0, 6.5])
    >>> t_k.tolist(), x_k.tolist()
    ([0.0, 2.0, 4.0], [5.0, 6.0, 6.5])
    """
    t, x = _series(t, x)
    keep = np.concatenate(([True], x[1:] != x[:-1]))
    return t[keep], x[keep]


def fopdt_step(t, gain, tau, dead_time, du=1.0, y0=0.0, t_step=0.0):
    r"""Step response of a first-order-plus-dead-time model.

    .. math:: y(t) = y_0 + K\,\Delta u\,\left(1 - e^{-(t - t_s - \theta)/\tau}\right)
              \quad (t - t_s \ge \theta), \qquad y_0 \text{ before}

    Parameters
    ----------
    t : array_like
        Times [s].
    gain : float
        Steady-state gain ``K`` [output unit per input unit].
    tau : float
        Time constant [s], > 0.
    dead_time : float
        Dead time ``theta`` [s], >= 0.
    du : float
        Size of the input step.
    y0 : float
        Output before the step.
    t_step : float
        Time of the step [s].

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> round(float(fopdt_step(150.0, gain=-2.0, tau=100.0, dead_time=50.0)), 4)   # K (1 - 1/e)
    -1.2642
    """
    if not tau > 0:
        raise ValueError(f"tau must be > 0 s; got {tau!r}")
    if not dead_time >= 0:
        raise ValueError(f"dead_time must be >= 0 s; got {dead_time!r}")
    s = np.asarray(t, dtype=float) - t_step - dead_time
    return y0 + gain * du * np.where(s > 0, -np.expm1(-np.maximum(s, 0.0) / tau), 0.0)


def _first_crossing(t, y, level, rising):
    """Time at which ``y`` first reaches ``level``, interpolated linearly between samples.

    The first sample must lie short of the level (the callers start from a sample that does),
    so the crossing always has a sample before it.
    """
    hit = y >= level if rising else y <= level
    if not hit.any():
        raise ValueError(f"the response never reaches {level!r}")
    k = int(np.argmax(hit))
    f = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


def fit_fopdt_two_point(t, y, du, t_step=0.0, tail=10):
    """Fit gain, time constant and dead time to a step response by two points.

    The times at which the response has covered 28.3 % and 63.2 % of its change are those of
    ``theta + tau/3`` and ``theta + tau`` in :func:`fopdt_step`, so
    ``tau = 1.5 (t63 - t28)`` and ``theta = t63 - tau`` (Smith 1972; Seborg et al. 2011,
    Section 7.2).

    The crossings are searched from the last sample at or before the step (``y0``) on, and
    interpolated linearly between the two samples around each.

    Parameters
    ----------
    t, y : array_like
        Times [s] and response, with at least one sample at or before the step.
    du : float
        Size of the input step, non-zero.
    t_step : float
        Time of the step [s].
    tail : int
        Number of last samples averaged for the final value (noise).

    Returns
    -------
    gain, tau, dead_time : float

    Raises
    ------
    ValueError
        For a zero ``du``, a response that does not change, or no sample before the step.

    References
    ----------
    1. C. L. Smith, *Digital Computer Process Control*, Intext, 1972.
    2. D. E. Seborg, T. F. Edgar, D. A. Mellichamp, F. J. Doyle, *Process Dynamics and
       Control*, 3rd ed., Wiley, 2011, Section 7.2.

    Examples
    --------
    >>> t = np.linspace(0.0, 1500.0, 15001)
    >>> y = fopdt_step(t, gain=-0.8, tau=200.0, dead_time=40.0, du=2.0, y0=365.0)
    >>> [round(v, 1) for v in fit_fopdt_two_point(t, y, du=2.0)]   # 28.3/63.2 % are rounded
    [-0.8, 199.8, 39.9]
    """
    t, y = _series(t, y, "y")
    if not du or not math.isfinite(du):
        raise ValueError(f"du must be a finite non-zero step; got {du!r}")
    if isinstance(tail, bool) or not isinstance(tail, int) or not 1 <= tail < len(y):
        raise ValueError(f"tail must be a whole number of samples 1..{len(y) - 1}; got {tail!r}")
    before = np.nonzero(t <= t_step)[0]
    if not len(before):
        raise ValueError(f"no sample at or before the step time {t_step!r} s")
    start = int(before[-1])          # the last sample before the step: y0, short of any level
    y0 = float(y[start])
    change = float(np.mean(y[-tail:])) - y0
    if change == 0:
        raise ValueError("the response does not change after the step")
    rising = change > 0
    t28 = _first_crossing(t[start:], y[start:], y0 + 0.283 * change, rising)
    t63 = _first_crossing(t[start:], y[start:], y0 + 0.632 * change, rising)
    tau = 1.5 * (t63 - t28)
    return change / du, tau, max(t63 - t_step - tau, 0.0)


def pade(dead_time, order):
    r"""Padé approximant of ``exp(-theta s)``: numerator and denominator coefficients.

    .. math:: e^{-\theta s} \approx \frac{\sum_k (-1)^k c_k (\theta s)^k}
              {\sum_k c_k (\theta s)^k}, \qquad
              c_k = \frac{(2n - k)!\, n!}{(2n)!\, k!\, (n - k)!}

    Parameters
    ----------
    dead_time : float
        ``theta`` [s], >= 0.
    order : int
        ``n``, 1 to 10.

    Returns
    -------
    num, den : numpy.ndarray
        Coefficients in descending powers of ``s``, ``den`` monic.

    Examples
    --------
    >>> num, den = pade(2.0, 1)          # (1 - theta s / 2) / (1 + theta s / 2) = (1 - s)/(1 + s)
    >>> num.tolist(), den.tolist()
    ([-1.0, 1.0], [1.0, 1.0])
    """
    if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 10:
        raise ValueError(f"order must be a whole number 1-10; got {order!r}")
    if not (math.isfinite(dead_time) and dead_time >= 0):
        raise ValueError(f"dead_time must be a finite time >= 0 s; got {dead_time!r}")
    if dead_time == 0:
        return np.array([1.0]), np.array([1.0])
    n = order
    c = np.array([math.factorial(2 * n - k) * math.factorial(n)
                  / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
                  for k in range(n + 1)])
    powers = c * dead_time ** np.arange(n + 1)
    num = (powers * (-1.0) ** np.arange(n + 1))[::-1]
    den = powers[::-1]
    return num / den[0], den / den[0]


def transport_delay(t, t_in, t_out, rise=1.0):
    """Time between the first rise of an inlet temperature and that of an outlet [s].

    Each first rise is the first time a signal stands ``rise`` above its first sample.

    Parameters
    ----------
    t : array_like
        Times [s].
    t_in, t_out : array_like
        Inlet and outlet temperatures [K], cleaned of dropouts.
    rise : float
        Threshold above the first sample [K], > 0.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If either signal never rises by ``rise``.

    Examples
    --------
    >>> t = np.arange(0.0, 10.0)
    >>> transport_delay(t, [0, 0, 2, 3, 3, 3, 3, 3, 3, 3], [0, 0, 0, 0, 0, 1, 2, 3, 3, 3])
    3.5
    """
    t, t_in = _series(t, t_in, "t_in")
    _, t_out = _series(t, t_out, "t_out")
    if not rise > 0:
        raise ValueError(f"rise must be > 0 K; got {rise!r}")
    first_in = _first_crossing(t, t_in, t_in[0] + rise, True)
    first_out = _first_crossing(t, t_out, t_out[0] + rise, True)
    return first_out - first_in


def capacity_from_warmup(t, t_e, q_in):
    """Engine heat capacity [J/K] from a warm-up with the thermostat shut.

    With ``phi = 0`` eq. (2.1) reads ``C_e dT_e/dt = Q_in``: the capacity is the heat input
    over the least-squares slope of ``T_e`` against time.

    Parameters
    ----------
    t : array_like
        Times of the warm-up [s], the thermostat shut throughout.
    t_e : array_like
        Engine temperature [K].
    q_in : float
        Heat input [W], constant over the warm-up (a steady engine speed).

    Returns
    -------
    float

    Examples
    --------
    >>> t = np.arange(0.0, 600.0, 10.0)
    >>> round(capacity_from_warmup(t, 293.15 + 4000.0 * t / 54e3, 4000.0))
    54000
    """
    t, t_e = _series(t, t_e, "t_e")
    if not q_in > 0:
        raise ValueError(f"q_in must be > 0 W; got {q_in!r}")
    slope = np.polyfit(t, t_e, 1)[0]
    if not slope > 0:
        raise ValueError(f"T_e does not rise over the window (slope {slope!r} K/s)")
    return float(q_in / slope)
