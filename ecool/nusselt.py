"""Nusselt-number correlations for the radiator film coefficients.

Air side: laminar flat plate, eq. (2.7) of Patil (2012). Coolant side: the
Sieder-Tate turbulent internal-flow correlation, eq. (2.8). Both enforce
their validity ranges by default; pass ``check_range=False`` to explore
outside them knowingly. The film coefficient follows from
:func:`heat_transfer_coefficient`, and :func:`ecool.radiator.overall_ua`
combines the two sides.

Functions are pure, SI, and accept floats or numpy arrays.
"""

import numpy as np

from ecool.radiator import _check_range, _out, _real_in, _references

__all__ = [
    "FLAT_PLATE_RE_CRITICAL",
    "nusselt_laminar_flat_plate",
    "nusselt_sieder_tate",
    "heat_transfer_coefficient",
    "reynolds_number",
    "prandtl_number",
]

FLAT_PLATE_RE_CRITICAL = 5.0e5
"""Transition Reynolds number of a flat-plate boundary layer [-] (Incropera Section 7.2)."""

_HINT = "; pass check_range=False to evaluate outside the validity range knowingly"

_REFERENCES = """\
    .. [1] Incropera, F. P. and DeWitt, D. P. *Fundamentals of Heat and Mass
       Transfer*, 5th ed. Wiley, 2002. Eqs. 7.30 and 8.61.
    .. [2] Sieder, E. N. and Tate, G. E. "Heat Transfer and Pressure Drop of
       Liquids in Tubes." *Industrial & Engineering Chemistry* 28(12),
       1429-1435, 1936.
    .. [3] Patil, R. B. (2012). *Mechatronic System Design - A Hydraulic-Based
       Engine Cooling System Design and Refinement of a Technical Elective
       Mechatronics Course*. MS thesis, Clemson University.
       Eqs. (2.7)-(2.8)."""

_with_references = _references(_REFERENCES)


@_with_references
def nusselt_laminar_flat_plate(Re, Pr, *, check_range=True):
    r"""Average Nusselt number of a laminar flat plate, eq. (2.7).

    Parameters
    ----------
    Re : float or array_like
        Reynolds number on the plate length, ``V L / nu`` [-], >= 0;
        laminar validity ``Re <= 5e5``.
    Pr : float or array_like
        Prandtl number [-], > 0; validity ``Pr >= 0.6``.
    check_range : bool, optional
        If True (default), raise when ``Re`` or ``Pr`` is outside the
        validity range.

    Returns
    -------
    float or ndarray
        Average Nusselt number :math:`\overline{Nu}_L = \bar h L / k` [-].

    Raises
    ------
    ValueError
        If ``Re < 0`` or ``Pr <= 0`` (always), if ``Re > 5e5`` or
        ``Pr < 0.6`` (with ``check_range``), or if an input is NaN/infinite.

    Notes
    -----
    .. math::
        \overline{Nu}_L = \frac{\bar h_L L}{k} = 0.664\,Re_L^{1/2} Pr^{1/3}
        \qquad (2.7)

    Incropera eq. 7.30 [1]_: isothermal plate, laminar boundary layer over
    the whole length (:math:`Re_L \le 5\times10^5`), :math:`Pr \ge 0.6`,
    properties at the film temperature. The thesis [3]_ applies it to the
    radiator fins with :math:`Re \approx 40\,000` for air speeds of 0-15 m/s,
    hence "laminar": that is consistent with the flat-plate transition
    Reynolds number of 5e5, although louvred radiator fins restart the
    boundary layer and are only idealised as flat plates.

    References
    ----------
    {references}

    Examples
    --------
    Incropera & DeWitt [1]_, Example 7.1: air at 6 kPa and 300 C over a
    0.5 m plate at 10 m/s, film properties at 437 K (nu = 5.21e-4 m^2/s,
    k = 0.0364 W/(m K), Pr = 0.687): Re = 9597, Nu = 57.4,
    h = 4.18 W/(m^2 K), q' = h L (T_inf - T_s) = 570 W/m:

    >>> Nu = nusselt_laminar_flat_plate(9597.0, 0.687)
    >>> round(Nu, 1)
    57.4
    >>> h = heat_transfer_coefficient(Nu, 0.0364, 0.5)
    >>> round(h, 2), round(h * 0.5 * (573.15 - 300.15))
    (4.18, 570)
    """
    Re = _real_in("Re", Re, 0)
    Pr = _real_in("Pr", Pr, 0, lo_open=True)
    if check_range:
        _check_range("Re", Re, hi=FLAT_PLATE_RE_CRITICAL,
                     hint=" (laminar flat plate, Incropera eq. 7.30)" + _HINT)
        _check_range("Pr", Pr, 0.6, hint=" (laminar flat plate, Incropera eq. 7.30)" + _HINT)
    return _out(0.664 * np.sqrt(Re) * np.cbrt(Pr))


@_with_references
def nusselt_sieder_tate(Re, Pr, mu=None, mu_s=None, *, L_over_D=None, check_range=True):
    r"""Sieder-Tate Nusselt number for turbulent flow in a tube, eq. (2.8).

    Parameters
    ----------
    Re : float or array_like
        Reynolds number on the (hydraulic) diameter [-], >= 0; validity
        ``Re >= 10000``.
    Pr : float or array_like
        Prandtl number at the bulk mean temperature [-], > 0; validity
        ``0.7 <= Pr <= 16700``.
    mu : float or array_like, optional
        Dynamic viscosity at the bulk mean temperature [Pa s], > 0. Give
        both ``mu`` and ``mu_s`` or neither (then the viscosity ratio is 1).
    mu_s : float or array_like, optional
        Dynamic viscosity at the wall (surface) temperature [Pa s], > 0.
    L_over_D : float or array_like, optional
        Tube length over diameter [-], > 0; validity ``L/D >= 10``. Checked
        only when given.
    check_range : bool, optional
        If True (default), raise when ``Re``, ``Pr`` or ``L_over_D`` is
        outside the validity range.

    Returns
    -------
    float or ndarray
        Nusselt number :math:`Nu_D = h D_h / k` [-].

    Raises
    ------
    ValueError
        If ``Re < 0``, ``Pr``, ``mu``, ``mu_s`` or ``L_over_D`` is not
        positive, only one of ``mu``/``mu_s`` is given, an input is
        NaN/infinite (always), or a value is outside the validity range (with
        ``check_range``).

    Notes
    -----
    .. math::
        Nu_D = \frac{h D_h}{k} = 0.027\,Re_D^{4/5} Pr^{1/3}
        \left(\frac{\mu}{\mu_s}\right)^{0.14} \qquad (2.8)

    Incropera eq. 8.61 [1]_, after Sieder & Tate [2]_; valid for
    :math:`0.7 \le Pr \le 16\,700`, :math:`Re_D \ge 10\,000`,
    :math:`L/D \ge 10`, fully developed turbulent flow, all properties
    but :math:`\mu_s` at the bulk mean temperature. The thesis [3]_ states the
    same ranges for the 34.3 cm radiator tubes. The coefficient 0.027 is
    Incropera's; some texts quote 0.023 for the same form.

    References
    ----------
    {references}

    Examples
    --------
    Documented example values of Caleb Bell's ``ht``
    (``turbulent_Sieder_Tate``): 286.918 without and 219.840 with a
    viscosity ratio of 0.01/0.067:

    >>> round(nusselt_sieder_tate(1e5, 1.2), 3)
    286.918
    >>> round(nusselt_sieder_tate(1e5, 1.2, mu=0.01, mu_s=0.067), 3)
    219.84

    By hand: Re = 1e4, Pr = 1 gives 0.027 x 10^3.2 = 42.8:

    >>> round(nusselt_sieder_tate(1e4, 1.0, L_over_D=50.0), 1)
    42.8
    """
    Re = _real_in("Re", Re, 0)
    Pr = _real_in("Pr", Pr, 0, lo_open=True)
    if (mu is None) != (mu_s is None):
        raise ValueError(
            f"mu and mu_s must be given together; got mu={mu!r}, mu_s={mu_s!r}"
        )
    ratio = 1.0
    if mu is not None:
        ratio = (_real_in("mu", mu, 0, lo_open=True, unit="Pa s")
                 / _real_in("mu_s", mu_s, 0, lo_open=True, unit="Pa s"))
    if L_over_D is not None:
        L_over_D = _real_in("L_over_D", L_over_D, 0, lo_open=True)
    if check_range:
        where = " (Sieder-Tate, Incropera eq. 8.61)" + _HINT
        _check_range("Re", Re, 1.0e4, hint=where)
        _check_range("Pr", Pr, 0.7, 16700.0, hint=where)
        if L_over_D is not None:
            _check_range("L_over_D", L_over_D, 10.0, hint=where)
    return _out(0.027 * Re**0.8 * np.cbrt(Pr) * ratio**0.14)


@_with_references
def heat_transfer_coefficient(Nu, k, L):
    r"""Convection coefficient from a Nusselt number, ``h = Nu k / L``.

    Parameters
    ----------
    Nu : float or array_like
        Nusselt number [-], >= 0.
    k : float or array_like
        Thermal conductivity of the fluid [W/(m K)], > 0.
    L : float or array_like
        Characteristic length the Nusselt number is based on (plate length
        or hydraulic diameter) [m], > 0.

    Returns
    -------
    float or ndarray
        Convection coefficient h [W/(m^2 K)].

    Raises
    ------
    ValueError
        If ``Nu < 0``, ``k`` or ``L`` is not positive, or an input is
        NaN/infinite.

    Notes
    -----
    .. math:: h = \frac{Nu\,k}{L}

    Definition on the left of eqs. (2.7) and (2.8) of [3]_.

    References
    ----------
    {references}

    Examples
    --------
    Incropera & DeWitt [1]_, Example 7.1: Nu = 57.4, k = 0.0364 W/(m K),
    L = 0.5 m give h = 4.18 W/(m^2 K):

    >>> round(heat_transfer_coefficient(57.4, 0.0364, 0.5), 2)
    4.18
    """
    Nu = _real_in("Nu", Nu, 0)
    k = _real_in("k", k, 0, lo_open=True, unit="W/(m K)")
    L = _real_in("L", L, 0, lo_open=True, unit="m")
    return _out(Nu * k / L)


@_with_references
def reynolds_number(V, L, nu):
    r"""Reynolds number ``Re = V L / nu``.

    Parameters
    ----------
    V : float or array_like
        Flow speed [m/s], >= 0.
    L : float or array_like
        Characteristic length [m], > 0.
    nu : float or array_like
        Kinematic viscosity [m^2/s], > 0.

    Returns
    -------
    float or ndarray
        Reynolds number [-].

    Raises
    ------
    ValueError
        If ``V < 0``, ``L`` or ``nu`` is not positive, or an input is
        NaN/infinite.

    Notes
    -----
    .. math:: Re_L = \frac{V L}{\nu}

    Below eq. (2.7) of [3]_.

    References
    ----------
    {references}

    Examples
    --------
    Incropera & DeWitt [1]_, Example 7.1: 10 m/s, 0.5 m, nu = 5.21e-4 m^2/s:

    >>> round(reynolds_number(10.0, 0.5, 5.21e-4))
    9597
    """
    V = _real_in("V", V, 0, unit="m/s")
    L = _real_in("L", L, 0, lo_open=True, unit="m")
    nu = _real_in("nu", nu, 0, lo_open=True, unit="m^2/s")
    return _out(V * L / nu)


@_with_references
def prandtl_number(nu, alpha):
    r"""Prandtl number ``Pr = nu / alpha``.

    Parameters
    ----------
    nu : float or array_like
        Kinematic viscosity [m^2/s], > 0.
    alpha : float or array_like
        Thermal diffusivity [m^2/s], > 0.

    Returns
    -------
    float or ndarray
        Prandtl number [-].

    Raises
    ------
    ValueError
        If ``nu`` or ``alpha`` is not positive, or an input is NaN/infinite.

    Notes
    -----
    .. math:: Pr = \frac{\nu}{\alpha}

    Below eq. (2.7) of [3]_.

    References
    ----------
    {references}

    Examples
    --------
    Air at 300 K, Incropera Table A.4 [1]_: nu = 15.89e-6 m^2/s and
    alpha = 22.5e-6 m^2/s (the table lists Pr = 0.707; its rounded entries
    give 0.706):

    >>> round(prandtl_number(15.89e-6, 22.5e-6), 3)
    0.706
    """
    nu = _real_in("nu", nu, 0, lo_open=True, unit="m^2/s")
    alpha = _real_in("alpha", alpha, 0, lo_open=True, unit="m^2/s")
    return _out(nu / alpha)
