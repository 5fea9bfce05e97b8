"""The command line: exit codes, one-line errors, the report files and report.json keys."""

import json
import subprocess
import sys
from importlib.resources import files
from xml.etree import ElementTree

import numpy as np
import pytest
from scipy import stats as st

from assessment.analysis import JSON_FIELDS
from assessment.cli import main
from assessment.report import OUTPUT_FILES

DATA = files("assessment") / "data"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "out"
    code = main(["-q", "report", str(DATA / "sample_survey.csv"),
                 "--items", str(DATA / "sample_items.csv"), "--out", str(out)])
    assert code == 0
    return out


def test_report_writes_every_file(report_dir):
    assert sorted(p.name for p in report_dir.iterdir()) == sorted(OUTPUT_FILES)
    for name in ("means.svg", "differences.svg"):
        root = ElementTree.parse(report_dir / name).getroot()      # well-formed XML
        assert root.tag == "{http://www.w3.org/2000/svg}svg"


def test_means_figure_is_on_the_instrument_scale(report_dir):
    root = ElementTree.parse(report_dir / "means.svg").getroot()
    labels = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    # y ticks of the 1-5 scale in each of the four goal panels; none at 0
    assert labels.count("1") == labels.count("5") == 4 and "0" not in labels
    # a marker per phase for each of the 4 terms and the pooled one in each of the 4 goal
    # panels, two more for the legend
    circles = list(root.iter("{http://www.w3.org/2000/svg}circle"))
    assert len(circles) == 4 * 5 * 2 + 2


def test_report_json_has_exactly_the_listed_keys(report_dir):
    data = json.loads((report_dir / "report.json").read_text())
    assert set(data) == {"terms", "pooled"}
    assert [t["term"] for t in data["terms"]] == ["Fall 2008", "Fall 2009", "Spring 2010",
                                                  "Spring 2011"]
    for term in data["terms"] + [data["pooled"]]:
        assert set(term) == {"term", "goals"}
        for goal in term["goals"]:
            assert tuple(goal) == JSON_FIELDS
    fall08_tb = data["terms"][0]["goals"][1]
    assert fall08_tb["post_sd"] == 0.0 and fall08_tb["alpha_post"] is None
    # F and p agree with scipy's paired t test on the JSON's own n: p = P(F(1, n-1) > F)
    assert fall08_tb["p"] == pytest.approx(st.f.sf(fall08_tb["F"], 1, fall08_tb["n"] - 1))


def test_report_md_has_both_tables_apa_sentences_and_items(report_dir):
    text = (report_dir / "report.md").read_text()
    assert "## Mean (SD)" in text and "## F (p)" in text
    assert "| Fall 2008 | pre mean (SD) | 3.23 (0.50) | 4.34 (0.41) |" in text
    data = json.loads((report_dir / "report.json").read_text())
    g = data["terms"][0]["goals"][0]
    # the sentence carries the JSON's own numbers, APA style (p without its leading zero)
    sentence = (f"- Fall 2008, Personal Growth (n = {g['n']}): pre M = {g['pre_mean']:.2f} "
                f"(SD = {g['pre_sd']:.2f}), post M = {g['post_mean']:.2f} (SD = "
                f"{g['post_sd']:.2f}); F(1, {g['df2']}) = {g['F']:.2f}, p = "
                f"{f'{g[chr(112)]:.3f}'[1:]}, d_z = {g['d_z']:.2f}, 95 % CI "
                f"[{g['d_z_ci'][0]:.2f}, {g['d_z_ci'][1]:.2f}], Hake's g = {g['g_hake']:.2f}.")
    assert sentence in text
    assert "| Fall 2008 | Personal Growth | Q1 |" in text           # per-item table


def test_report_html_is_self_contained(report_dir):
    page = (report_dir / "report.html").read_text()
    assert page.count("<svg ") == 2 and page.count('<figure role="img"') == 2
    assert "means.svg" not in page and "<table>" in page


def test_means_csv_layout_like_table_3_1(report_dir):
    lines = (report_dir / "means.csv").read_text().splitlines()
    assert lines[0] == "Term,Phase,Personal Growth,Team Building,Mechanics/Engineering,Human Factors"
    assert lines[2] == "Fall 2008,post mean (SD),3.60 (0.52),5.00 (0.00),4.61 (0.23),4.92 (0.28)"


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "s.csv"
    bad.write_text("student_id,term,phase,Q1\na,T,pre,x\n")
    code = main(["report", str(bad), "--items", str(DATA / "sample_items.csv"),
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"assessment: error: {bad}, row 2, column Q1: answer 'x' is not a "
                             "number nor a label")


def test_never_overwrites_an_input_file(tmp_path, capsys):
    survey = tmp_path / "report.md"
    survey.write_bytes((DATA / "sample_survey.csv").read_bytes())
    before = survey.read_bytes()
    code = main(["report", str(survey), "--items", str(DATA / "sample_items.csv"),
                 "--out", str(tmp_path)])
    assert code == 2 and survey.read_bytes() == before
    assert "is an input file" in capsys.readouterr().err


def test_check_command_prints_counts_and_flags(capsys):
    assert main(["check", str(DATA / "table_3_2.csv")]) == 0
    out = capsys.readouterr().out
    assert "Spring 2010: n = 22–23" in out and "1 pair(s) that no df2 can give" in out
    assert main(["check", "--strict", str(DATA / "table_3_2.csv")]) == 1


def test_python_dash_m_runs_without_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "assessment", "check", str(tmp_path / "x.csv")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1


def test_three_phase_report(tmp_path):
    rng = np.random.default_rng(4)
    lines = ["student_id,term,phase,Q1,Q2"]
    for s in range(12):
        base = rng.integers(1, 4)
        for j, phase in enumerate(["pre", "mid", "post"]):
            lines.append(f"s{s},T1,{phase}," + ",".join(
                str(int(np.clip(base + j + rng.integers(-1, 2), 1, 5))) for _ in range(2)))
    (tmp_path / "s.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "i.csv").write_text("item,goal\nQ1,G\nQ2,G\n")
    assert main(["-q", "report", str(tmp_path / "s.csv"), "--items", str(tmp_path / "i.csv"),
                 "--out", str(tmp_path / "o")]) == 0
    goal = json.loads((tmp_path / "o" / "report.json").read_text())["terms"][0]["goals"][0]
    assert (goal["df1"], goal["df2"]) == (2, 22)
    assert "pre mean (SD)" in (tmp_path / "o" / "means.md").read_text()
    assert "mid mean (SD)" in (tmp_path / "o" / "means.md").read_text()


def test_three_phases_show_the_greenhouse_geisser_p_and_pairwise(tmp_path):
    rng = np.random.default_rng(6)
    lines = ["student_id,term,phase,Q1,Q2"]
    for s in range(15):
        base = rng.integers(1, 4)
        for j, phase in enumerate(["Week 12", "week 1", "WEEK 6"]):   # file order is not time
            lines.append(f"s{s},T1,{phase}," + ",".join(
                str(int(np.clip(base + [2, 0, 1][j] + rng.integers(-1, 2), 1, 5)))
                for _ in range(2)))
    (tmp_path / "s.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "i.csv").write_text("item,goal\nQ1,G\nQ2,G\n")
    assert main(["-q", "report", str(tmp_path / "s.csv"), "--items", str(tmp_path / "i.csv"),
                 "--out", str(tmp_path / "o")]) == 0
    goal = json.loads((tmp_path / "o" / "report.json").read_text())["terms"][0]["goals"][0]
    assert [(c["a"], c["b"]) for c in goal["pairwise"]] == [
        ("week 1", "WEEK 6"), ("week 1", "Week 12"), ("WEEK 6", "Week 12")]
    assert "G F (p; p_GG)" in (tmp_path / "o" / "f_tests.md").read_text()
    assert "## Pairwise comparisons (Holm)" in (tmp_path / "o" / "report.md").read_text()


def test_points_text_is_each_coordinate_as_num_writes_it():
    # the points of a figure are formatted at once (one %-format, ten replacements): the
    # same text as a call of _num per value, also for values that round to .x0 or .00
    import numpy as np

    from assessment.svg import _num, _quoted_nums

    rng = np.random.default_rng(1)
    values = np.concatenate([rng.uniform(-600, 600, 5000), np.round(rng.uniform(0, 600, 500), 1),
                             np.arange(-20.0, 600.0), [0.0, -0.0, 0.004, 0.005, 99.995, 1e-9]])
    expected = "".join(f'<circle cx="{_num(a)}" cy="{_num(b)}" r="1.6"/>'
                       for a, b in zip(values[0::2].tolist(), values[1::2].tolist()))
    assert _quoted_nums('<circle cx="%f" cy="%f" r="1.6"/>', values.tolist()) == expected
    # one decimal (the figures' points), values ending in .0 and .x alike
    values = np.concatenate([values, np.round(rng.uniform(0, 600, 500))])
    expected = "".join(f'<circle cx="{_num(a, 1)}" cy="{_num(b, 1)}" r="1.6"/>'
                       for a, b in zip(values[0::2].tolist(), values[1::2].tolist()))
    assert _quoted_nums('<circle cx="%f" cy="%f" r="1.6"/>', values.tolist(),
                        decimals=1) == expected


def test_figures_draw_the_reports_own_means_and_intervals(tmp_path):
    # the error bars are the rows' means, SDs and mean change (computed once, from the
    # pairs' counts), not the scores again: changing a row moves its bar; a term with one
    # complete student (no statistics) is drawn from its scores
    from assessment.analysis import analyze
    from assessment.plots import plot_differences, plot_means
    from assessment.survey import survey_from_arrays

    rng = np.random.default_rng(4)
    n = 30
    student = [f"s{i}" for i in range(n) for _ in range(2)] + ["x", "x"]
    term = ["A"] * (2 * n) + ["B", "B"]
    phase = ["pre", "post"] * (n + 1)
    scores = rng.integers(1, 6, (2 * n + 2, 2)).astype(np.uint8)
    analysis = analyze(survey_from_arrays(student, term, phase, ["Q1", "Q2"], scores,
                                          {"G": ["Q1", "Q2"]}))
    row = analysis.row("A", "G")
    g = next(g for g in analysis.scores if g.term == "A")
    assert row["means"] == pytest.approx(g.values.mean(0).tolist(), rel=1e-12)
    assert row["sds"] == pytest.approx(g.values.std(0, ddof=1).tolist(), rel=1e-12)
    first = {}
    for plot in (plot_means, plot_differences):
        plot(analysis, tmp_path / "a.svg")
        first[plot] = (tmp_path / "a.svg").read_text()
    row["means"], row["mean_diff"] = [m + 1 for m in row["means"]], row["mean_diff"] + 1
    for plot in (plot_means, plot_differences):
        plot(analysis, tmp_path / "b.svg")
        assert (tmp_path / "b.svg").read_text() != first[plot]


def test_differences_sample_spreads_over_the_group_and_its_offsets_over_the_slot():
    # the drawn students: all of a small group; of a large one, SHOWN of them, each once,
    # from the first to within one step of the last (not the first SHOWN of the file)
    from assessment.plots import SHOWN, _jitter, _shown

    assert _shown(SHOWN) is None
    for n in (SHOWN + 1, 1_000, 123_457):
        pick = _shown(n)
        assert pick.size == SHOWN and np.all(np.diff(pick) > 0)
        assert pick[0] == 0 and n - n / SHOWN - 1 <= pick[-1] < n
    # offsets in [-half, half), every tenth of the slot holding a tenth of them (a Weyl
    # sequence's counts stay within a few of it; random offsets' would be off by ~sqrt(n/10))
    for size in (7, 500, 10_000):
        x = _jitter(size, 0.25)
        assert np.all((-0.25 <= x) & (x < 0.25))
        counts = np.histogram(x, bins=10, range=(-0.25, 0.25))[0]
        assert np.all(np.abs(counts - size / 10) <= 3), counts
