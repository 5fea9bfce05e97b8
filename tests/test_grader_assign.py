"""``grader assign``: the handout holds no solution and no hidden case."""

import json

import pytest

from grader.assign import assign
from grader.labs import load_lab
from grader.notebook import cell_source, solution_text
from grader_support import LAB_DIR


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    out = tmp_path_factory.mktemp("assign")
    return assign(str(LAB_DIR), out=out)


def _hidden_numbers(lab):
    for q in lab.questions:
        for case in q.hidden:
            for value in list(case.args) + list(case.kwargs.values()):
                if isinstance(value, float):
                    yield value


def test_student_version_holds_no_solution_line(handout):
    text = handout["notebook"].read_text()
    master = load_lab(str(LAB_DIR)).master
    lines = solution_text(master)
    assert len(lines) >= 6
    for line in lines:
        assert line not in text, line
    assert "driving difference" not in text  # markdown solution
    assert "instructor check" not in text    # cell tagged hidden


def test_handout_holds_no_hidden_case(handout):
    lab = load_lab(str(LAB_DIR)).lab
    numbers = list(_hidden_numbers(lab))
    assert len(numbers) >= 8
    for path in (handout["notebook"], handout["checks"]):
        text = path.read_text()
        for value in numbers:
            assert repr(value) not in text, (path.name, value)
    checks = json.loads(handout["checks"].read_text())
    counts = {q["name"]: len(q["cases"]) for q in checks["questions"]}
    assert counts == {q.name: len(q.public) for q in lab.questions}


def test_outputs_cleared_metadata_kept_and_check_cells_added(handout):
    nb = json.loads(handout["notebook"].read_text())
    assert nb["metadata"]["grader"]["lab"] == "example"
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(c["outputs"] == [] and c["execution_count"] is None for c in code)
    sources = [cell_source(c) for c in code]
    for q in ("q1", "q2", "q3", "q4", "q5", "q6"):
        assert f'check("{q}")' in sources
    assert "ECOOL_LABS_FROM" in sources[0] and "from grader import check" in sources[1]
    assert 'raise NotImplementedError("q1: write this part")' in sources[3]


def test_manifest_lists_questions_and_points(handout):
    manifest = json.loads(handout["manifest"].read_text())
    assert manifest["max_score"] == 10.0
    assert manifest["questions"][0]["forbid"] == ["coolref.thermal.newton_temperature"]
