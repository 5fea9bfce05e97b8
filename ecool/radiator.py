"""Radiator heat exchanger: effectiveness-NTU relations, heat rate and ``UA``.

Equations (2.4)-(2.6) and (2.9) of Patil (2012) with the standard
effectiveness-NTU relations of Incropera & DeWitt (2002), Section 11.4. The
Nusselt correlations (2.7)-(2.8) that give the film coefficients live in
:mod:`ecool.nusselt`.

All functions are pure, take SI values (W, K, kg/s, J/(kg K), m^2) and accept
floats or numpy arrays (broadcast together). A scalar input gives a ``float``.
Fluid properties are arguments, never module constants.
"""

from typing import NamedTuple

import numpy as np

__all__ = [
    "ARRANGEMENTS",
    "CapacityRates",
    "OutletTemperatures",
    "capacity_rates",
    "ntu",
    "effectiveness",
    "effectiveness_crossflow_unmixed",
    "effectiveness_counterflow",
    "effectiveness_parallel_flow",
    "heat_rate",
    "effectiveness_from_heat_rate",
    "outlet_temperatures",
    "energy_imbalance",
    "overall_ua",
]

_REFERENCES = """\
    .. [1] Incropera, F. P. and DeWitt, D. P. *Fundamentals of Heat and Mass
       Transfer*, 5th ed. Wiley, 2002. Section 11.4, Table 11.3.
    .. [2] Kays, W. M. and London, A. L. *Compact Heat Exchangers*, 3rd ed.
       McGraw-Hill, 1984.
    .. [3] Patil, R. B. (2012). *Mechatronic System Design - A Hydraulic-Based
       Engine Cooling System Design and Refinement of a Technical Elective
       Mechatronics Course*. MS thesis, Clemson University.
       Eqs. (2.4)-(2.9)."""


def _references(text):
    """Decorator putting the numbered reference list ``text`` in a docstring.

    Replaces the line ``{references}`` under the References heading, so the
    list is written once per module and numbered the same in every function.
    """
    def decorate(func):
        if func.__doc__:  # None under python -OO
            func.__doc__ = func.__doc__.replace("    {references}\n", text + "\n")
        return func
    return decorate


_with_references = _references(_REFERENCES)


# --------------------------------------------------------------------------- checks
def _as_real(name, value):
    """Return ``value`` as a float array; reject non-numbers, NaN and infinity."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a real number or an array of real numbers; got {value!r}"
        ) from None
    for test, what in ((np.isnan, "not NaN"), (np.isinf, "finite")):
        bad = test(arr)
        if bad.any():
            raise ValueError(f"{name} must be {what}; got {_got(arr, bad)}")
    return arr


def _got(arr, bad):
    """Describe the first offending element of ``arr`` (mask ``bad``)."""
    if arr.ndim == 0:
        return repr(float(arr))
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    return f"{float(arr[idx])!r} at index {idx[0] if len(idx) == 1 else idx}"


def _check_range(name, arr, lo=None, hi=None, *, lo_open=False, hi_open=False,
                 unit="", hint=""):
    """Raise ``ValueError`` naming ``name``, the range and the value if outside."""
    bad = np.zeros(arr.shape, dtype=bool)
    if lo is not None:
        bad |= (arr <= lo) if lo_open else (arr < lo)
    if hi is not None:
        bad |= (arr >= hi) if hi_open else (arr > hi)
    if not bad.any():
        return
    if lo is not None and hi is not None:
        rng = f"within {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    elif lo is not None:
        rng = f"{'>' if lo_open else '>='} {lo:g}"
    else:
        rng = f"{'<' if hi_open else '<='} {hi:g}"
    unit = f" {unit}" if unit else ""
    raise ValueError(f"{name} must be {rng}{unit}; got {_got(arr, bad)}{hint}")


def _real_in(name, value, lo=None, hi=None, **kw):
    arr = _as_real(name, value)
    _check_range(name, arr, lo, hi, **kw)
    return arr


def _out(x):
    """A 0-d result as ``float``, anything else as ``ndarray``."""
    return float(x) if np.ndim(x) == 0 else x


# --------------------------------------------------------------------------- capacity
class CapacityRates(NamedTuple):
    """Heat capacity rates of a two-stream exchanger."""

    C_min: float
    """Smaller capacity rate [W/K]."""
    C_max: float
    """Larger capacity rate [W/K]."""
    Cr: float
    """Capacity ratio ``C_min / C_max`` [-]."""


@_with_references
def capacity_rates(m_dot_hot, cp_hot, m_dot_cold, cp_cold):
    r"""Heat capacity rates ``C = m_dot cp`` of both streams and their ratio.

    Parameters
    ----------
    m_dot_hot : float or array_like
        Mass flow rate of the hot stream (coolant) [kg/s], >= 0.
    cp_hot : float or array_like
        Specific heat of the hot stream [J/(kg K)], > 0.
    m_dot_cold : float or array_like
        Mass flow rate of the cold stream (air) [kg/s], >= 0.
    cp_cold : float or array_like
        Specific heat of the cold stream [J/(kg K)], > 0.

    Returns
    -------
    CapacityRates
        ``(C_min, C_max, Cr)``: [W/K], [W/K], [-]. ``Cr`` is 0 when both
        streams are stagnant (``C_max = 0``).

    Raises
    ------
    ValueError
        If a flow rate is negative, a specific heat is not positive, or an
        input is NaN or infinite.

    Notes
    -----
    .. math::
        C_{min} = \min(\dot m_h c_{p,h}, \dot m_c c_{p,c}),\quad
        C_r = C_{min} / C_{max}

    Definitions below eqs. (2.5) and (2.6) of [3]_; Incropera Section 11.4 [1]_.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.4: gas 1.5 kg/s at 1000 J/(kg K),
    water 1 kg/s at 4197 J/(kg K), so C_min = 1500 W/K and Cr = 0.357:

    >>> c = capacity_rates(1.5, 1000.0, 1.0, 4197.0)
    >>> c.C_min, c.C_max, round(c.Cr, 3)
    (1500.0, 4197.0, 0.357)
    """
    m_h = _real_in("m_dot_hot", m_dot_hot, 0, unit="kg/s")
    c_h = _real_in("cp_hot", cp_hot, 0, lo_open=True, unit="J/(kg K)")
    m_c = _real_in("m_dot_cold", m_dot_cold, 0, unit="kg/s")
    c_c = _real_in("cp_cold", cp_cold, 0, lo_open=True, unit="J/(kg K)")
    C_hot, C_cold = m_h * c_h, m_c * c_c
    C_min, C_max = np.minimum(C_hot, C_cold), np.maximum(C_hot, C_cold)
    with np.errstate(divide="ignore", invalid="ignore"):
        Cr = np.where(C_max > 0, C_min / np.where(C_max > 0, C_max, 1.0), 0.0)
    return CapacityRates(_out(C_min), _out(C_max), _out(Cr))


@_with_references
def ntu(UA, C_min):
    r"""Number of transfer units ``NTU = UA / C_min``.

    Parameters
    ----------
    UA : float or array_like
        Overall conductance [W/K], >= 0.
    C_min : float or array_like
        Smaller heat capacity rate [W/K], > 0.

    Returns
    -------
    float or ndarray
        NTU [-].

    Raises
    ------
    ValueError
        If ``UA`` is negative, ``C_min`` is not positive, or either is NaN.

    Notes
    -----
    .. math:: NTU = \frac{UA}{C_{min}}

    Below eq. (2.6) of [3]_; Incropera eq. 11.24 [1]_.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.4: U = 100 W/(m^2 K), A = 40 m^2,
    C_min = 1500 W/K, NTU = 2.67:

    >>> round(ntu(100.0 * 40.0, 1500.0), 2)
    2.67
    """
    UA = _real_in("UA", UA, 0, unit="W/K")
    C_min = _real_in("C_min", C_min, 0, lo_open=True, unit="W/K")
    return _out(UA / C_min)


# --------------------------------------------------------------------------- effectiveness
def _ntu_cr(ntu_, cr):
    n = _real_in("ntu", ntu_, 0)
    c = _real_in("cr", cr, 0, 1)
    return np.broadcast_arrays(n, c)


@_with_references
def effectiveness_crossflow_unmixed(ntu, cr):
    r"""Effectiveness of a single-pass cross-flow exchanger, both fluids unmixed.

    The approximate correlation used by the thesis for the radiator, eq. (2.6).
    The thesis text calls it "counterflow"; it is in fact the standard
    approximate relation for *cross-flow with both fluids unmixed*
    (Incropera & DeWitt [1]_, Table 11.3, eq. 11.32), which is the right
    model for a tube-and-fin radiator.

    Parameters
    ----------
    ntu : float or array_like
        Number of transfer units [-], >= 0.
    cr : float or array_like
        Capacity ratio ``C_min / C_max`` [-], within [0, 1].

    Returns
    -------
    float or ndarray
        Effectiveness [-], within [0, 1].

    Raises
    ------
    ValueError
        If ``ntu < 0``, ``cr`` is outside [0, 1], or an input is NaN/infinite.

    Notes
    -----
    .. math::
        \varepsilon = 1 - \exp\left[\frac{1}{C_r} NTU^{0.22}
        \left\{\exp\left(-C_r NTU^{0.78}\right) - 1\right\}\right]
        \qquad (2.6)

    Evaluated as :math:`1 - \exp[NTU\,\mathrm{expm1}(-x)/x]` with
    :math:`x = C_r NTU^{0.78}`, which is exact algebra, avoids the
    cancellation for small :math:`C_r` and gives the limit
    :math:`\varepsilon = 1 - e^{-NTU}` at :math:`C_r = 0` without a division
    by zero. Compared with the exact solution (charted by Kays & London [2]_;
    checked here against the integral form in Caleb Bell's ``ht``), the
    approximation is within 0.02 in
    :math:`\varepsilon` for NTU <= 10 and within 0.035 up to NTU = 50. Near
    NTU = 0.3 with :math:`C_r` close to 1 it falls up to 0.006 below the
    parallel-flow value, which the exact solution never does.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.4 (finned-tube cross-flow, both
    unmixed): NTU = 2.67, Cr = 0.357; the book reads 0.82 off Fig. 11.14,
    eq. (2.6) gives 0.845 (the exact solution is 0.836):

    >>> round(effectiveness_crossflow_unmixed(4000 / 1500, 1500 / 4197), 3)
    0.845

    Limits: no transfer at NTU = 0; ``1 - exp(-NTU)`` at Cr = 0:

    >>> effectiveness_crossflow_unmixed(0.0, 0.5)
    0.0
    >>> round(effectiveness_crossflow_unmixed(1.0, 0.0), 6)
    0.632121
    """
    n, c = _ntu_cr(ntu, cr)
    x = c * n**0.78
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(x > 0, np.expm1(-x) / np.where(x > 0, x, 1.0), -1.0)
    return _out(-np.expm1(n * ratio))


@_with_references
def effectiveness_counterflow(ntu, cr):
    r"""Effectiveness of a counterflow exchanger.

    Parameters
    ----------
    ntu : float or array_like
        Number of transfer units [-], >= 0.
    cr : float or array_like
        Capacity ratio ``C_min / C_max`` [-], within [0, 1].

    Returns
    -------
    float or ndarray
        Effectiveness [-], within [0, 1].

    Raises
    ------
    ValueError
        If ``ntu < 0``, ``cr`` is outside [0, 1], or an input is NaN/infinite.

    Notes
    -----
    .. math::
        \varepsilon = \frac{1 - \exp[-NTU(1 - C_r)]}
        {1 - C_r \exp[-NTU(1 - C_r)]},\qquad
        \varepsilon = \frac{NTU}{1 + NTU}\ (C_r = 1)

    Incropera eq. 11.29a-b [1]_. Written with :math:`d = 1 - C_r` as
    :math:`-\mathrm{expm1}(-NTU d) / [-\mathrm{expm1}(-NTU d) + d e^{-NTU d}]`,
    which tends smoothly to the :math:`C_r = 1` form. Not in the thesis [3]_,
    which uses cross-flow (2.6); given for comparison.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.1 (oil-water counterflow, U = 38.1
    W/(m^2 K), L = 65.9 m, D = 25 mm): with C_oil = 213.1 W/K and C_water =
    835.6 W/K the effectiveness-NTU route returns the example's oil outlet of
    60 C from its 100 C inlet and 30 C water inlet:

    >>> import math
    >>> UA = 38.1 * math.pi * 0.025 * 65.9
    >>> eps = effectiveness_counterflow(UA / 213.1, 213.1 / 835.6)
    >>> round(100 - eps * (100 - 30), 1)
    60.0

    >>> effectiveness_counterflow(1.0, 1.0)
    0.5
    """
    n, c = _ntu_cr(ntu, cr)
    d = 1.0 - c
    num = -np.expm1(-n * d)
    den = num + d * np.exp(-n * d)
    with np.errstate(divide="ignore", invalid="ignore"):
        eps = np.where(d > 0, num / np.where(d > 0, den, 1.0), n / (1.0 + n))
    return _out(eps)


@_with_references
def effectiveness_parallel_flow(ntu, cr):
    r"""Effectiveness of a parallel-flow (co-current) exchanger.

    Parameters
    ----------
    ntu : float or array_like
        Number of transfer units [-], >= 0.
    cr : float or array_like
        Capacity ratio ``C_min / C_max`` [-], within [0, 1].

    Returns
    -------
    float or ndarray
        Effectiveness [-], within [0, 1 / (1 + Cr)].

    Raises
    ------
    ValueError
        If ``ntu < 0``, ``cr`` is outside [0, 1], or an input is NaN/infinite.

    Notes
    -----
    .. math::
        \varepsilon = \frac{1 - \exp[-NTU(1 + C_r)]}{1 + C_r}

    Incropera eq. 11.28a [1]_. Not in the thesis [3]_; given for comparison.

    References
    ----------
    {references}
    Examples
    --------
    Balanced streams can at best share the temperature difference:

    >>> effectiveness_parallel_flow(50.0, 1.0)
    0.5
    >>> round(effectiveness_parallel_flow(5.0, 0.7), 4)
    0.5881
    """
    n, c = _ntu_cr(ntu, cr)
    return _out(-np.expm1(-n * (1.0 + c)) / (1.0 + c))


_EFFECTIVENESS = {
    "crossflow_unmixed": effectiveness_crossflow_unmixed,
    "counterflow": effectiveness_counterflow,
    "parallel_flow": effectiveness_parallel_flow,
}
ARRANGEMENTS = tuple(_EFFECTIVENESS)
"""Flow arrangements accepted by :func:`effectiveness`."""


@_with_references
def effectiveness(ntu, cr, arrangement="crossflow_unmixed"):
    r"""Effectiveness for a named flow arrangement.

    Parameters
    ----------
    ntu : float or array_like
        Number of transfer units [-], >= 0.
    cr : float or array_like
        Capacity ratio [-], within [0, 1].
    arrangement : str, optional
        One of :data:`ARRANGEMENTS`: ``"crossflow_unmixed"`` (thesis eq. 2.6,
        default), ``"counterflow"``, ``"parallel_flow"``.

    Returns
    -------
    float or ndarray
        Effectiveness [-].

    Raises
    ------
    ValueError
        If ``arrangement`` is unknown, or as the arrangement's function.

    Notes
    -----
    .. math:: \varepsilon = f(NTU, C_r, \text{arrangement})

    Dispatches to :func:`effectiveness_crossflow_unmixed` (eq. 2.6 of [3]_),
    :func:`effectiveness_counterflow` or :func:`effectiveness_parallel_flow`
    (Incropera Section 11.4 [1]_).

    References
    ----------
    {references}
    Examples
    --------
    >>> effectiveness(1.0, 1.0, "counterflow")
    0.5
    """
    try:
        func = _EFFECTIVENESS[arrangement]
    except (KeyError, TypeError):
        raise ValueError(
            f"arrangement must be one of {', '.join(map(repr, ARRANGEMENTS))}; "
            f"got {arrangement!r}"
        ) from None
    return func(ntu, cr)


# --------------------------------------------------------------------------- heat rate
def _temperature(name, value):
    return _real_in(name, value, 0, lo_open=True, unit="K")


@_with_references
def heat_rate(eps, C_min, T_hot_in, T_cold_in):
    r"""Heat rate from the effectiveness, eqs. (2.4)-(2.5).

    Parameters
    ----------
    eps : float or array_like
        Effectiveness [-], within [0, 1].
    C_min : float or array_like
        Smaller heat capacity rate [W/K], >= 0.
    T_hot_in : float or array_like
        Hot-stream (coolant) inlet temperature [K], > 0.
    T_cold_in : float or array_like
        Cold-stream (air) inlet temperature [K], > 0.

    Returns
    -------
    float or ndarray
        Heat rate from the hot to the cold stream [W]; negative if
        ``T_hot_in < T_cold_in``.

    Raises
    ------
    ValueError
        If ``eps`` is outside [0, 1], ``C_min < 0``, a temperature is not
        positive (kelvin expected), or an input is NaN/infinite.

    Notes
    -----
    .. math::
        q = \varepsilon\, q_{max},\qquad
        q_{max} = C_{min}(T_{h,i} - T_{c,i}) \qquad (2.4), (2.5)

    Incropera eq. 11.18 and Section 11.4 [1]_.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.4 with its chart value eps = 0.82:
    q = 0.82 x 1500 x (250 - 35) = 2.64e5 W:

    >>> heat_rate(0.82, 1500.0, 523.15, 308.15)
    264450.0
    """
    e = _real_in("eps", eps, 0, 1)
    C = _real_in("C_min", C_min, 0, unit="W/K")
    Th = _temperature("T_hot_in", T_hot_in)
    Tc = _temperature("T_cold_in", T_cold_in)
    return _out(e * C * (Th - Tc))


@_with_references
def effectiveness_from_heat_rate(q, C_min, T_hot_in, T_cold_in):
    r"""Effectiveness from a known (e.g. measured) heat rate, eqs. (2.4), (2.9).

    Parameters
    ----------
    q : float or array_like
        Heat rate from the hot to the cold stream [W].
    C_min : float or array_like
        Smaller heat capacity rate [W/K], > 0.
    T_hot_in : float or array_like
        Hot-stream inlet temperature [K], > 0.
    T_cold_in : float or array_like
        Cold-stream inlet temperature [K], > 0, different from ``T_hot_in``.

    Returns
    -------
    float or ndarray
        ``q / q_max`` [-]. Not clipped: a value outside [0, 1] flags data
        that violate the second law or an inconsistent ``C_min``.

    Raises
    ------
    ValueError
        If ``C_min`` is not positive, a temperature is not positive, the two
        inlet temperatures are equal, or an input is NaN/infinite.

    Notes
    -----
    .. math::
        \varepsilon = \frac{q}{C_{min}(T_{h,i} - T_{c,i})}
        = \frac{c_{p,c}\dot m_c \phi (T_e - T_r)}
        {c_{p,a}\dot m_{a} (T_e - T_\infty)} \qquad (2.4), (2.9)

    Eq. (2.9) of [3]_ is this ratio with the coolant heat rate in the
    numerator and the air taken as the ``C_min`` stream.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.3: q = 1 x 4197 x 90 W, C_min =
    1888.65 W/K, inlets 300 C and 35 C, eps = 0.755:

    >>> round(effectiveness_from_heat_rate(4197.0 * 90, 1888.65, 573.15, 308.15), 3)
    0.755
    """
    q = _as_real("q", q)
    C = _real_in("C_min", C_min, 0, lo_open=True, unit="W/K")
    Th = _temperature("T_hot_in", T_hot_in)
    Tc = _temperature("T_cold_in", T_cold_in)
    dT = Th - Tc
    if (dT == 0).any():
        raise ValueError(
            f"T_hot_in must differ from T_cold_in (q_max = 0); got "
            f"T_hot_in = T_cold_in = {_got(np.broadcast_to(Th, dT.shape), dT == 0)}"
        )
    return _out(q / (C * dT))


class OutletTemperatures(NamedTuple):
    """Outlet temperatures of both streams."""

    T_hot_out: float
    """Hot-stream outlet temperature [K]."""
    T_cold_out: float
    """Cold-stream outlet temperature [K]."""


@_with_references
def outlet_temperatures(q, C_hot, C_cold, T_hot_in, T_cold_in):
    r"""Outlet temperatures from an energy balance on each stream.

    Parameters
    ----------
    q : float or array_like
        Heat rate from the hot to the cold stream [W].
    C_hot : float or array_like
        Hot-stream capacity rate ``m_dot cp`` [W/K], > 0.
    C_cold : float or array_like
        Cold-stream capacity rate ``m_dot cp`` [W/K], > 0.
    T_hot_in : float or array_like
        Hot-stream inlet temperature [K], > 0.
    T_cold_in : float or array_like
        Cold-stream inlet temperature [K], > 0.

    Returns
    -------
    OutletTemperatures
        ``(T_hot_out, T_cold_out)`` [K].

    Raises
    ------
    ValueError
        If a capacity rate is not positive, a temperature is not positive, or
        an input is NaN/infinite.

    Notes
    -----
    .. math::
        T_{h,o} = T_{h,i} - \frac{q}{C_h},\qquad
        T_{c,o} = T_{c,i} + \frac{q}{C_c}

    The two forms of q below eq. (2.5) of [3]_; Incropera eqs. 11.6b, 11.7b
    [1]_. Use :func:`energy_imbalance` to check a result.

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.4: q = 2.64e5 W, C_h = 1500 W/K,
    C_c = 4197 W/K, inlets 250 C and 35 C; outlets 73.7 C and 98.0 C:

    >>> T = outlet_temperatures(264450.0, 1500.0, 4197.0, 523.15, 308.15)
    >>> round(T.T_hot_out - 273.15, 1), round(T.T_cold_out - 273.15, 1)
    (73.7, 98.0)
    """
    q = _as_real("q", q)
    Ch = _real_in("C_hot", C_hot, 0, lo_open=True, unit="W/K")
    Cc = _real_in("C_cold", C_cold, 0, lo_open=True, unit="W/K")
    Th = _temperature("T_hot_in", T_hot_in)
    Tc = _temperature("T_cold_in", T_cold_in)
    return OutletTemperatures(_out(Th - q / Ch), _out(Tc + q / Cc))


@_with_references
def energy_imbalance(C_hot, C_cold, T_hot_in, T_hot_out, T_cold_in, T_cold_out):
    r"""Heat given up by the hot stream minus heat taken up by the cold stream.

    Parameters
    ----------
    C_hot : float or array_like
        Hot-stream capacity rate [W/K], >= 0.
    C_cold : float or array_like
        Cold-stream capacity rate [W/K], >= 0.
    T_hot_in, T_hot_out : float or array_like
        Hot-stream inlet and outlet temperatures [K], > 0.
    T_cold_in, T_cold_out : float or array_like
        Cold-stream inlet and outlet temperatures [K], > 0.

    Returns
    -------
    float or ndarray
        :math:`C_h(T_{h,i} - T_{h,o}) - C_c(T_{c,o} - T_{c,i})` [W]; zero for
        an adiabatic exchanger.

    Raises
    ------
    ValueError
        If a capacity rate is negative, a temperature is not positive, or an
        input is NaN/infinite.

    Notes
    -----
    .. math::
        \Delta = C_h (T_{h,i} - T_{h,o}) - C_c (T_{c,o} - T_{c,i})

    Both expressions for q below eq. (2.5) of [3]_ must agree.

    References
    ----------
    {references}
    Examples
    --------
    Outlets from :func:`outlet_temperatures` close the balance:

    >>> T = outlet_temperatures(264450.0, 1500.0, 4197.0, 523.15, 308.15)
    >>> abs(energy_imbalance(1500.0, 4197.0, 523.15, T.T_hot_out,
    ...                      308.15, T.T_cold_out)) < 1e-6
    True
    """
    Ch = _real_in("C_hot", C_hot, 0, unit="W/K")
    Cc = _real_in("C_cold", C_cold, 0, unit="W/K")
    Thi, Tho = _temperature("T_hot_in", T_hot_in), _temperature("T_hot_out", T_hot_out)
    Tci, Tco = _temperature("T_cold_in", T_cold_in), _temperature("T_cold_out", T_cold_out)
    return _out(Ch * (Thi - Tho) - Cc * (Tco - Tci))


# --------------------------------------------------------------------------- UA
@_with_references
def overall_ua(h_air, A_air, h_coolant, A_coolant, eta_o=1.0, R_wall=0.0):
    r"""Overall conductance ``UA`` from the air-side and coolant-side films.

    Parameters
    ----------
    h_air : float or array_like
        Air-side convection coefficient [W/(m^2 K)], > 0 (eq. 2.7 via
        :func:`ecool.nusselt.heat_transfer_coefficient`).
    A_air : float or array_like
        Air-side (finned) surface area [m^2], > 0.
    h_coolant : float or array_like
        Coolant-side convection coefficient [W/(m^2 K)], > 0 (eq. 2.8).
    A_coolant : float or array_like
        Coolant-side (tube inner) surface area [m^2], > 0.
    eta_o : float or array_like, optional
        Overall surface efficiency of the finned air side [-], within (0, 1];
        1 for a bare surface (default).
    R_wall : float or array_like, optional
        Wall (and fouling) resistance [K/W], >= 0; default 0.

    Returns
    -------
    float or ndarray
        UA [W/K].

    Raises
    ------
    ValueError
        If a coefficient or area is not positive, ``eta_o`` is outside (0, 1],
        ``R_wall < 0``, or an input is NaN/infinite.

    Notes
    -----
    Thermal resistances in series (Incropera Section 11.2 [1]_):

    .. math::
        \frac{1}{UA} = \frac{1}{\eta_o h_a A_a} + R_w + \frac{1}{h_c A_c}

    The thesis [3]_ computes the air-side and coolant-side coefficients from
    eqs. (2.7) and (2.8) and combines them into the ``UA`` of eq. (2.6).

    References
    ----------
    {references}
    Examples
    --------
    Incropera & DeWitt [1]_, Example 11.1: h_i = 2250 and h_o = 38.8
    W/(m^2 K) give U = 38.1 W/(m^2 K) (per unit area, thin wall):

    >>> round(overall_ua(38.8, 1.0, 2250.0, 1.0), 1)
    38.1
    """
    ha = _real_in("h_air", h_air, 0, lo_open=True, unit="W/(m^2 K)")
    Aa = _real_in("A_air", A_air, 0, lo_open=True, unit="m^2")
    hc = _real_in("h_coolant", h_coolant, 0, lo_open=True, unit="W/(m^2 K)")
    Ac = _real_in("A_coolant", A_coolant, 0, lo_open=True, unit="m^2")
    eta = _real_in("eta_o", eta_o, 0, 1, lo_open=True)
    Rw = _real_in("R_wall", R_wall, 0, unit="K/W")
    return _out(1.0 / (1.0 / (eta * ha * Aa) + Rw + 1.0 / (hc * Ac)))
