"""Figure questions: a figure reduced to bounded data in the sandbox, judged in the parent.

Every figure below is drawn by hand with matplotlib; the expected verdicts follow from
what was drawn (a label without a unit, a sign flipped, a log axis), not from a run of the
code under test.
"""

import base64
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from grader.errors import AuthoringError  # noqa: E402
from grader.exercise import Case, Question  # noqa: E402
from grader.feedback import student_markdown  # noqa: E402
from grader.figure_check import FigureCheck, figure_pngs, label_unit, parse_summary  # noqa: E402
from grader.figures import MAX_AXES, MAX_LINES, MAX_POINTS, figure_answer, figure_value  # noqa: E402
from grader.mutate import mutants  # noqa: E402
from grader.protocol import decode_value, encode_message  # noqa: E402
from grader.runner import Settings, _judge_question  # noqa: E402
from grader.cases import CaseSpec  # noqa: E402
from grader.worker import encode_answer  # noqa: E402
from grader_support import write_notebook  # noqa: E402

T = np.linspace(350.0, 370.0, 41)             # K
CHECK = FigureCheck(rtol=1e-3, xunits=("K",), yunits=("-",))


def draw(sign=1.0, xlabel="coolant temperature [K]", ylabel="opening [-]", yscale="linear",
         xlim=None, extra=False):
    """The reference drawing, with one thing changed by the keyword given."""
    fig, ax = plt.subplots()
    ax.plot(T, sign * (T - 350.0) / 20.0, label="opening")
    if extra:
        ax.plot(T, np.zeros_like(T), label="closed")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_yscale(yscale)
    if xlim:
        ax.set_xlim(*xlim)
    return fig


def wire(func, *args, **kwargs):
    """What the parent decodes: the summary made as the sandbox makes it, encoded, decoded."""
    return decode_value(encode_answer(figure_answer(func, args, kwargs)))


REFERENCE = wire(draw)


def test_the_reference_figure_passes_against_itself():
    verdict = CHECK.compare(REFERENCE, wire(draw))
    assert verdict.passed, verdict.message


@pytest.mark.parametrize("change, kind, words", [
    ({"xlabel": ""}, "wrong_label", "x axis has no label"),
    ({"ylabel": "opening"}, "wrong_label", "'opening' names no unit"),
    ({"xlabel": "coolant temperature [°C]"}, "wrong_label", "names the unit '°C'; accepted: K"),
    ({"sign": -1.0}, "wrong_value", "points off"),
    ({"yscale": "log"}, "wrong_scale", "y axis is log; expected linear"),
    ({"xlim": (300.0, 400.0)}, "wrong_limits", "x limits 300 to 400"),
    ({"extra": True}, "wrong_lines", "2 lines plotted; expected 1"),
])
def test_each_mistake_is_caught_and_named(change, kind, words):
    verdict = CHECK.compare(REFERENCE, wire(draw, **change))
    assert not verdict.passed
    assert verdict.kind == kind
    assert words in verdict.message and "\n" not in verdict.message


def test_the_sign_error_reports_the_worst_point():
    # y = -(T - 350)/20 against +(T - 350)/20: the largest gap, 2, is at T = 370 K (y = 1 there).
    verdict = CHECK.compare(REFERENCE, wire(draw, sign=-1.0))
    assert "40 of 41 points off" in verdict.message
    assert "worst at x = 370: expected y = 1, obtained -1" in verdict.message


def test_lines_are_read_at_the_reference_x_within_the_tolerance():
    # The same straight line sampled at 7 other points: linear interpolation is exact on it.
    def coarse():
        fig, ax = plt.subplots()
        x = np.linspace(350.0, 370.0, 7)
        ax.plot(x, (x - 350.0) / 20.0)
        ax.set_xlabel("T [K]")
        ax.set_ylabel("phi (-)")
        return fig
    assert CHECK.compare(REFERENCE, wire(coarse)).passed
    # 0.2 % of the range (1) off everywhere: beyond rtol = 1e-3, inside rtol = 3e-3.
    shifted = wire(lambda: _shifted(0.002))
    assert not CHECK.compare(REFERENCE, shifted).passed
    assert FigureCheck(rtol=3e-3, limits=None).compare(REFERENCE, shifted).passed


def _shifted(dy):
    fig = draw()
    line = fig.axes[0].get_lines()[0]
    line.set_ydata(line.get_ydata() + dy)
    return fig


def test_a_line_covering_less_than_the_reference_fails():
    def half():
        fig, ax = plt.subplots()
        ax.plot(T[:20], (T[:20] - 350.0) / 20.0)
        ax.set_xlabel("T [K]")
        ax.set_ylabel("phi [-]")
        ax.set_xlim(350.0, 370.0)
        ax.set_ylim(-0.05, 1.05)
        return fig
    verdict = CHECK.compare(REFERENCE, wire(half))
    assert verdict.kind == "wrong_value" and "x covers 350 to 359.5" in verdict.message


def test_a_loop_is_compared_point_by_point():
    up = np.linspace(350.0, 370.0, 21)
    loop_t = np.concatenate([up, up[::-1]])
    loop_y = np.concatenate([(up - 352.0) / 20.0, (up[::-1] - 348.0) / 20.0])

    def loop(dy=0.0):
        fig, ax = plt.subplots()
        ax.plot(loop_t, loop_y + dy)
        ax.set_xlabel("T [K]")
        ax.set_ylabel("phi [-]")
        return fig
    ref = wire(loop)
    assert CHECK.compare(ref, wire(loop)).passed
    assert CHECK.compare(ref, wire(loop, 0.01)).kind == "wrong_value"


def test_a_gap_in_the_reference_line_is_not_compared():
    def gapped(y_gap):
        fig, ax = plt.subplots()
        y = (T - 350.0) / 20.0
        y[10] = y_gap                                   # matplotlib draws nothing at a NaN
        ax.plot(T, y)
        ax.set_xlabel("T [K]")
        ax.set_ylabel("phi [-]")
        return fig
    ref = wire(gapped, np.nan)
    assert CHECK.compare(ref, wire(gapped, np.nan)).passed
    assert CHECK.compare(ref, wire(draw)).passed        # the student's line without the gap
    assert not CHECK.compare(ref, wire(gapped, 5.0)).passed


def test_lines_match_by_label_and_ignore_unlabelled_extras():
    check = FigureCheck(match="label", limits=None)
    ref = wire(draw)
    got = wire(draw, extra=True)
    assert check.compare(ref, got).passed
    renamed = wire(lambda: _relabel(draw(), "phi"))
    verdict = check.compare(ref, renamed)
    assert verdict.kind == "wrong_lines" and "no line labelled 'opening'" in verdict.message


def _relabel(fig, label):
    fig.axes[0].get_lines()[0].set_label(label)
    return fig


def test_a_function_that_draws_with_pyplot_and_returns_nothing_is_read():
    def pyplot_only():
        plt.plot(T, (T - 350.0) / 20.0)
        plt.xlabel("T [K]")
        plt.ylabel("phi [-]")
    assert CHECK.compare(REFERENCE, wire(pyplot_only)).passed
    assert plt.get_fignums() == []           # closed after the call


def test_an_earlier_open_figure_is_not_taken_for_the_calls():
    left_open = draw()
    try:
        got = wire(lambda: 3.0)
    finally:
        plt.close(left_open)
    assert got == {"figure": False, "returned": "float"}


def test_a_variable_holding_fig_and_ax_is_read():
    fig = draw()
    value = decode_value(encode_answer(figure_value((fig, fig.axes[0]))))
    assert CHECK.compare(REFERENCE, value).passed
    assert decode_value(encode_answer(figure_value(None)))["figure"] is False


def test_nothing_drawn_is_one_line_naming_the_question():
    q = Question("q7", function="plot_loop", points=2, reference=draw, compare=CHECK,
                 public=[Case()])
    spec = CaseSpec("public", 0, (), {}, REFERENCE)
    answer = {"found": True, "callable": True, "params": [], "varargs": False, "hits": [],
              "results": [{"value": encode_answer(figure_answer(lambda: None, (), {}))}]}
    out = _judge_question(q, answer, [spec], set(), Settings())
    assert out["score"] == 0.0
    assert out["reason"] == "q7: plot_loop draws no figure"
    assert out["cases"][0]["kind"] == "no_figure"
    assert "returned NoneType and opened no matplotlib figure" in out["cases"][0]["message"]


def test_an_empty_figure_draws_nothing():
    verdict = CHECK.compare(REFERENCE, wire(lambda: plt.figure()))
    assert verdict.kind == "no_figure" and "no axes" in verdict.message


def test_a_huge_figure_stays_bounded():
    def huge():
        fig, axes = plt.subplots(2, 3, figsize=(400, 300))    # 6 axes, an enormous canvas
        for ax in axes.flat[:1]:
            for k in range(12):
                ax.plot(np.arange(3000.0), np.full(3000, float(k)))
        return fig
    summary = figure_answer(huge, (), {})
    assert len(summary["axes"]) == MAX_AXES
    first = summary["axes"][0]
    assert first["n_lines"] == 12 and len(first["lines"]) == MAX_LINES
    line = first["lines"][0]
    assert line["n"] == 3000 and line["x"].size == MAX_POINTS
    assert line["x"][0] == 0.0 and line["x"][-1] == 2999.0     # the ends are kept
    message = encode_message({"op": "answer", "value": encode_answer(summary)})
    # 10 lines kept x 2 x 1000 doubles in base64 (213 kB) and a PNG of at most 80 kB in base64.
    assert len(message) < MAX_LINES * 2 * MAX_POINTS * 8 * 4 / 3 + 80_000 + 10_000
    png = base64.b64decode(summary["png"]) if summary["png"] else b""
    assert len(png) <= 60_000


class _Hostile(Axes):
    """An Axes whose reads misbehave: a label that raises, a title that is not a string."""

    name = "hostile"

    def get_xlabel(self):
        raise RuntimeError("no label for you")

    def get_title(self, loc="center"):
        return 12345


def test_odd_objects_in_a_figure_become_neutral_values():
    from matplotlib.projections import register_projection
    register_projection(_Hostile)

    def odd():
        fig = plt.figure()
        ax = fig.add_subplot(projection="hostile")
        ax.plot(["a", "b", "c"], [1.0, 2.0, 3.0])          # categories: not numbers
        return fig
    summary = decode_value(encode_answer(figure_answer(odd, (), {})))
    ax = summary["axes"][0]
    assert ax["xlabel"] == "" and ax["title"] == ""
    assert ax["lines"][0]["n"] == 3 and ax["lines"][0]["x"].size == 0
    verdict = FigureCheck(limits=None).compare(REFERENCE, summary)
    assert verdict.kind == "wrong_label"


@pytest.mark.parametrize("sent", [
    None, 3.0, "figure", [], {"figure": "yes"}, {"figure": True},
    {"figure": True, "png": "", "axes": [{}]},
    {"figure": True, "png": "", "axes": [dict(REFERENCE["axes"][0], lines="x")]},
    {"figure": True, "png": "", "axes": [dict(REFERENCE["axes"][0], xlim=[1, 2])]},
    {"figure": True, "png": "", "axes": [REFERENCE["axes"][0]] * (MAX_AXES + 1)},
    {"figure": True, "png": "", "axes": [dict(REFERENCE["axes"][0], lines=[
        dict(REFERENCE["axes"][0]["lines"][0], x=np.zeros(MAX_POINTS + 1))])]},
    {"figure": False, "returned": "x" * 10_000},
])
def test_a_malformed_summary_is_a_wrong_type_never_an_exception(sent):
    assert parse_summary(sent) is None
    verdict = CHECK.compare(REFERENCE, sent)
    assert not verdict.passed and verdict.kind == "wrong_type"


def test_feedback_shows_both_figures_for_public_cases_only():
    case = {"group": "public", "name": "public 1", "label": None, "passed": False,
            "kind": "wrong_value", "message": "m", "args": [], "kwargs": {},
            "expected": REFERENCE, "obtained": wire(draw, sign=-1.0), "tolerance": "t"}
    assert REFERENCE["png"] and all(figure_pngs(case))
    hidden = dict(case, group="hidden", name="hidden 1")
    assert figure_pngs(hidden) is None
    fake = dict(case, obtained=dict(case["obtained"], png=base64.b64encode(b"<svg/>").decode()))
    assert figure_pngs(fake)[0] is None                 # not a PNG: not shown
    result = {"student": "s", "status": "graded", "score": 0.0, "max_score": 2.0, "message": "",
              "questions": [{"name": "q7", "function": "plot_loop", "points": 2.0, "score": 0.0,
                             "status": "failed", "reason": "", "cases": [case, hidden]}]}
    lab = type("L", (), {"title": "t", "name": "t", "questions": []})()
    text = student_markdown(result, lab)
    assert text.count("data:image/png;base64,") == 2
    assert "q7, public 1: your figure (left), the reference (right)" in text
    assert "hidden 1" in text and "q7, hidden 1" not in text
    assert "figure: opening [-] against coolant temperature [K], 1 line(s)" in text


def test_the_settings_survive_the_self_check_file():
    spec = json.loads(json.dumps(CHECK.to_dict()))
    again = FigureCheck(**{k: v for k, v in spec.items() if k != "kind"})
    assert again == CHECK


@pytest.mark.parametrize("label, unit", [
    ("T [K]", "K"), ("opening (-)", "-"), ("$T_e$ [°C]", "°C"), ("power [ kW ]", "kW"),
    ("T", None), ("[K]", None), ("T [K] at the inlet", None),
])
def test_label_units(label, unit):
    assert label_unit(label) == unit


def test_bad_settings_are_authoring_errors():
    with pytest.raises(AuthoringError, match="xunits must be a tuple"):
        FigureCheck(xunits="K")
    with pytest.raises(AuthoringError, match="match must be one of order, label"):
        FigureCheck(match="colour")
    with pytest.raises(AuthoringError, match="limits must be a finite number"):
        FigureCheck(limits=-1.0)


def test_the_unit_operator_drops_and_changes_label_units():
    src = ("def f(ax):\n    # BEGIN SOLUTION\n    ax.set_xlabel('time [s]')\n"
           "    ax.set_ylabel('T (K)', fontsize=8)\n    # END SOLUTION\n")
    labels = {m.label for m in mutants(src, operators=("unit",))}
    assert labels == {"unit: ax.set_xlabel('time [s]') -> ax.set_xlabel('time')",
                      "unit: ax.set_xlabel('time [s]') -> ax.set_xlabel('time [min]')",
                      "unit: ax.set_ylabel('T (K)', fontsize=8) -> ax.set_ylabel('T', fontsize=8)",
                      "unit: ax.set_ylabel('T (K)', fontsize=8) -> ax.set_ylabel('T (°C)', fontsize=8)"}


def _checks_file(tmp_path):
    """A self-check file with one public figure case, as ``grader assign`` writes it."""
    from grader.protocol import encode_value
    data = {"lab": "figs", "version": "0", "questions": [{
        "name": "q7", "function": "plot", "kind": "function", "points": 2.0, "params": [],
        "hint": "", "credit": "share", "no_public": "", "compare": CHECK.to_dict(), "forbid": [],
        "cases": [{"args": [], "kwargs": [], "label": None, "expected": encode_value(REFERENCE)}]}]}
    path = tmp_path / "figs.checks.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.parametrize("sign, score", [(1.0, 2.0), (-1.0, 0.0)])
def test_the_self_check_judges_the_figure_and_shows_both(tmp_path, sign, score):
    from grader.check import check
    report = check("q7", namespace={"plot": lambda: draw(sign=sign)}, checks=str(_checks_file(tmp_path)))
    assert report.questions[0]["score"] == score
    png = report.plots["q7"]                        # the two figures side by side
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    assert plt.get_fignums() == []


def test_a_figure_question_needs_pyplot_preloaded(tmp_path):
    from grader.labs import load_lab
    lab = tmp_path / "figlab"
    lab.mkdir()
    (lab / "exercises.py").write_text(
        "from grader.exercise import Case, Lab, Question\n"
        "from grader.figure_check import FigureCheck\n"
        "LAB = Lab(name='figlab', questions=[Question('q1', function='plot', points=1,\n"
        "          compare=FigureCheck(), public=[Case()])])\n", encoding="utf-8")
    write_notebook(lab / "master.ipynb", ["# QUESTION q1\ndef plot():\n    pass\n"])
    with pytest.raises(AuthoringError, match="question 'q1' checks a figure: add "
                                             "'matplotlib.pyplot' to Lab"):
        load_lab(str(lab))


def test_the_sandbox_renders_the_png_of_public_cases_only(tmp_path, monkeypatch):
    # feedback shows no figure of a hidden case (test above), so its PNG, most of a figure
    # summary's cost, is never drawn; its lines are still judged
    from grader import runner
    from grader.grade import grade
    lab = tmp_path / "figlab"
    lab.mkdir()
    (lab / "exercises.py").write_text(
        "from grader.exercise import Case, Lab, Question\n"
        "from grader.figure_check import FigureCheck\n"
        "LAB = Lab(name='figlab', preload=['matplotlib.pyplot'], questions=[Question('q1',\n"
        "          function='plot', points=1, reference='master', params=('k',),\n"
        "          compare=FigureCheck(), public=[Case(1.0)], hidden=[Case(2.0)])])\n",
        encoding="utf-8")
    source = ("# QUESTION q1\nimport matplotlib.pyplot as plt\ndef plot(k):\n"
              "    fig, ax = plt.subplots()\n    ax.plot([0.0, 1.0], [0.0, {}])\n    return fig\n")
    write_notebook(lab / "master.ipynb", [source.format("k")])
    write_notebook(tmp_path / "amy.ipynb", [source.format("-k")])      # a sign wrong
    answers = []
    ask = runner._Run.ask
    monkeypatch.setattr(runner._Run, "ask", lambda run, sb, q, specs: answers.append(
        ([s.group for s in specs], ask(run, sb, q, specs))) or answers[-1][1])
    report = grade(str(lab), [str(tmp_path / "amy.ipynb")], out=tmp_path / "out", progress=False)
    assert report.results[0]["score"] == 0.0
    assert [g for g, _ in answers] == [["public"], ["hidden"]]
    pngs = [decode_value(msg["results"][0]["value"])["png"] for _, msg in answers]
    assert pngs[0] and base64.b64decode(pngs[0]).startswith(b"\x89PNG") and pngs[1] == ""
    hidden = report.results[0]["questions"][0]["cases"][1]
    assert hidden["group"] == "hidden" and not hidden["passed"]


def test_a_summary_without_its_png_keeps_everything_else():
    with_png = figure_answer(draw, (), {})
    without = figure_answer(draw, (), {}, png=False)
    assert with_png["png"] and without["png"] == ""
    assert json.dumps(encode_answer({**with_png, "png": ""})) == json.dumps(encode_answer(without))
