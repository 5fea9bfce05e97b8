"""Lab 1 (thermostat) answers as other students write them, and a copier's disguise.

For the similarity tests and benchmark: ``STYLES`` holds, per question, ways of writing the
function that differ from the shipped correct submission in algorithm and habits (clip
instead of branches, a decay form of the lag, ...); :func:`disguise` renames every name a
cell binds, rewrites the comments and re-spaces the lines, as a student hiding a copy would.
"""

import ast
import re

__all__ = ["STYLES", "disguise"]

STYLES = {
    "q1": ["""def opening(T, T_low, T_high, psi):
    frac = (T - T_low) / (T_high - T_low)
    return float(np.clip(frac, 0.0, 1.0) * psi)
""", """def opening(T, T_low, T_high, psi):
    x = min(max(T, T_low), T_high)
    return psi * (x - T_low) / (T_high - T_low)
"""],
    "q2": ["""def lag_exact(u, dt, tau, y0):
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    decay = np.exp(-dt / tau)
    state = y0
    for k in range(u.size):
        state = u[k] + (state - u[k]) * decay
        out[k] = state
    return out
""", """def lag_exact(u, dt, tau, y0):
    a = np.exp(-dt / tau)
    ys = [y0]
    for x in u:
        ys.append(a * ys[-1] + (1 - a) * x)
    return np.array(ys[1:])
"""],
    "q3": ["""def play(u, h, y0):
    result = np.zeros(len(u))
    y = y0
    for i, x in enumerate(u):
        if x - y > h:
            y = x - h
        elif y - x > h:
            y = x + h
        result[i] = y
    return result
""", """def play(u, h, y0):
    y, out = y0, []
    for x in u:
        y = min(max(y, x - h), x + h)
        out.append(y)
    return np.asarray(out)
"""],
    "q4": ["""def thermostat_opening(T, dt, tau, h):
    wax = lag_exact(T, dt, tau, T[0])
    tp = play(wax, h, wax[0])
    return np.array([opening(t, 358.15, 368.15, 0.9) for t in tp])
"""],
}


def disguise(source, suffix):
    """Rename the names ``source`` binds (``name`` -> ``name_<suffix(name)>``), reword comments.

    Parameters
    ----------
    source : str
        A code cell (returned unchanged when it does not parse).
    suffix : callable
        Name -> text appended to it.

    Returns
    -------
    str
    """
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return source
    bound = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    bound |= {n.arg for n in ast.walk(tree) if isinstance(n, ast.arg)}
    for name in sorted(bound, key=len, reverse=True):
        source = re.sub(rf"\b{re.escape(name)}\b", f"{name}_{suffix(name)}", source)
    source = re.sub(r"#.*", "# in my own words", source).replace(" = ", "=")
    return source.replace("\n", "\n\n")
