"""Batch sweeps: many controllers on one profile through the compiled loop, in one call.

:func:`sweep` runs N PID or P-only controllers of ``ecool.fastloop`` over a profile, in
parallel over the machine's cores, and returns per run the metrics lab 4 tunes against:
the mean and the peak of ``|T_e - T_ref|`` over a window (Table 2.1's measure), the fan
drive's hydraulic energy over it and its mean power ``P_sys`` (eq. 2.19).
:func:`write_csv` writes them as one table.
"""

import csv
import math
import os
import tempfile

import numpy as np

from . import fastloop
from .controllers import PID, POnly

__all__ = ["sweep", "write_csv", "METRIC_COLUMNS"]

METRIC_COLUMNS = ("kind", "kp", "ki", "kd", "bias", "mean_abs_e_K", "peak_abs_e_K",
                  "fan_energy_J", "P_sys_W")


def _controllers(controllers):
    """The controllers as PID/POnly objects: a sequence of them, or rows of PID gains."""
    if isinstance(controllers, (PID, POnly)):
        raise ValueError("controllers must be a sequence of controllers or an (N, 3) array of "
                         "PID gains (kp, ki, kd); got a single controller (wrap it in a list)")
    items = list(controllers) if not isinstance(controllers, np.ndarray) else None
    if items is not None and items and all(isinstance(c, (PID, POnly)) for c in items):
        return items
    try:
        gains = np.asarray(controllers, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("controllers must be PID/POnly objects or an (N, 3) array of PID "
                         "gains (kp, ki, kd)") from None
    if gains.ndim != 2 or gains.shape[1] != 3 or gains.shape[0] == 0:
        raise ValueError(f"controllers as gains must be an (N, 3) array (kp, ki, kd), N >= 1; "
                         f"got shape {gains.shape}")
    out = []
    for row, (kp, ki, kd) in enumerate(gains):
        if not all(math.isfinite(g) for g in (kp, ki, kd)):
            raise ValueError(f"controllers row {row}: gains must be finite; got "
                             f"({kp!r}, {ki!r}, {kd!r})")
        try:
            out.append(PID(float(kp), float(ki), float(kd)))
        except ValueError as exc:
            raise ValueError(f"controllers row {row}: {exc}") from None
    return out


def _window(window, t_start, t_end, dt_out):
    try:
        t0, t1 = (float(x) for x in window)
    except (TypeError, ValueError):
        raise ValueError(f"window must be two times (t0, t1) [s]; got {window!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and t_start <= t0 and t0 + dt_out <= t1
            and t1 <= t_end):
        raise ValueError(f"window must satisfy {t_start!r} <= t0, t0 + dt_out <= t1 <= "
                         f"{t_end!r} s (the simulated time); got ({t0!r}, {t1!r})")
    return t0, t1


def sweep(profile, controllers, *, window=None, params=None, t_end=None, dt_out=1.0,
          load_torque=0.0, workers=None, max_step=fastloop.MAX_STEP):
    r"""Run many controllers on one profile through the compiled loop; metrics per run.

    Parameters
    ----------
    profile : Profile
        Engine speed and ram-air history with set point.
    controllers : sequence of PID or POnly, or array_like
        The runs: controller objects, or an ``(N, 3)`` array of PID gains ``kp`` [V/K],
        ``ki`` [V/(K s)], ``kd`` [V s/K] (derivative filter, limits and anti-windup as
        :class:`ecool.controllers.PID`).
    window : tuple of float, optional
        ``(t0, t1)`` [s] over which the metrics are taken; default the whole run.
    params : PlantParameters, optional
    t_end : float, optional
        End time [s]; default ``profile.t_end``.
    dt_out : float
        Sample period [s] of the error samples (as ``simulate``'s output).
    load_torque : float
        Engine brake load [N m].
    workers : int, optional
        Threads (default: every core numba sees).
    max_step : float
        Longest RK4 step [s].

    Returns
    -------
    dict of numpy.ndarray
        One entry per ``METRIC_COLUMNS``: ``kind`` (``"pid"`` or ``"p"``), the gains
        and ``bias`` [V], ``mean_abs_e_K`` and ``peak_abs_e_K`` (over the samples in the
        window), ``fan_energy_J`` (integral of :math:`P_L Q_L` between the window's first
        samples at or after ``t0`` and ``t1``) and ``P_sys_W``, that energy over that time,
        eq. (2.19) (the rule of ``SimulationResult.mean_hydraulic_power``).

    Raises
    ------
    ValueError
        For an empty or malformed controller set (naming the row), a window outside the
        run, or a bad ``workers``, ``t_end``, ``dt_out`` or ``max_step``.

    Examples
    --------
    >>> from ecool import engine_test
    >>> m = sweep(engine_test(1), [[0.7, 0.008, 0.28], [1.4, 0.016, 0.28]], window=(2203, 2545))
    >>> bool(m["mean_abs_e_K"][1] < m["mean_abs_e_K"][0])
    True
    """
    runs = _controllers(controllers)
    times = fastloop.sample_times(profile, t_end, dt_out)
    t_start, end = float(profile.t[0]), float(profile.t_end if t_end is None else t_end)
    t0, t1 = _window((t_start, end) if window is None else window, times[0], times[-1],
                     dt_out)
    ks = np.array([fastloop.controller_vector(c) for c in runs])
    previous = None
    if workers is not None:
        previous = fastloop.threads()
        fastloop.set_threads(workers)
    try:
        m = fastloop.run_metrics(profile, ks, (t0, t1), params=params, t_end=end,
                                 dt_out=dt_out, load_torque=load_torque, max_step=max_step)
    finally:
        if previous is not None:
            fastloop.set_threads(previous)
    return {"kind": np.array(["pid" if k[0] == 1.0 else "p" for k in ks]),
            "kp": ks[:, 1], "ki": ks[:, 2], "kd": ks[:, 3], "bias": ks[:, 8],
            "mean_abs_e_K": m[:, 0], "peak_abs_e_K": m[:, 1], "fan_energy_J": m[:, 2],
            "P_sys_W": m[:, 2] / (m[:, 4] - m[:, 3])}


def write_csv(metrics, path, *, overwrite=False):
    """Write :func:`sweep`'s metrics as CSV, one row per run (temporary file, then renamed).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`sweep`.
    path : str or path-like
    overwrite : bool
        Replace an existing file.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    FileNotFoundError
        If the folder of ``path`` does not exist.
    """
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path}: exists; refusing to overwrite (use overwrite)")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{path}: the folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(METRIC_COLUMNS)
            for row in zip(*(metrics[c] for c in METRIC_COLUMNS)):
                writer.writerow([row[0]] + [f"{x:.9g}" for x in row[1:]])
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
