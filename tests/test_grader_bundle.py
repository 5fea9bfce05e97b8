"""``grader bundle`` and ``run_autograder``, run against a temporary autograder root.

The expected scores are the lab's own ``submissions/expected.json`` (written by hand from
the lab's questions), so the Gradescope path must give what local grading gives. Where
the tests run as root, ``run_autograder`` runs in a child without CAP_SYS_ADMIN whose
namespace calls seccomp refuses, as in Gradescope's Docker containers.
"""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from grader import chroot_tree, confine
from grader.autograder import prepare
from grader.cli import main
from grader.exercise import Case, Question
from grader.errors import AuthoringError

REPO = Path(__file__).resolve().parents[1]
LAB = REPO / "labs" / "01_thermostat"
EXPECTED = json.loads((LAB / "submissions" / "expected.json").read_text())


@pytest.fixture(scope="module")
def bundle_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("bundle") / "autograder.zip"
    assert main(["-q", "bundle", str(LAB), "--out", str(out)]) == 0
    return out


def _root(tmp_path, bundle_zip, notebooks):
    root = tmp_path / "autograder"
    with zipfile.ZipFile(bundle_zip) as zf:
        zf.extractall(root / "source")
    (root / "submission").mkdir()
    for name, src in notebooks.items():
        (root / "submission" / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src, root / "submission" / name)
    return root


def _container_conditions():
    if os.geteuid() == 0:
        confine.drop_capabilities([confine.CAP_SYS_ADMIN])
        confine.seccomp_deny(confine.NAMESPACES)


def _run_autograder(root):
    script = root / "source" / "run_autograder"
    os.chmod(script, 0o755)
    env = dict(os.environ, AUTOGRADER_ROOT=str(root), GRADER_PYTHON=sys.executable,
               PYTHONPATH=str(REPO))
    env.pop("GRADER_ISOLATION", None)
    run = subprocess.run(["bash", str(script)], env=env, capture_output=True, text=True, timeout=900,
                         preexec_fn=_container_conditions)
    assert run.returncode == 0, run.stderr
    return json.loads((root / "results" / "results.json").read_text())


def test_the_zip_has_gradescope_layout(bundle_zip):
    with zipfile.ZipFile(bundle_zip) as zf:
        names = set(zf.namelist())
        modes = {i.filename: i.external_attr >> 16 for i in zf.infolist()}
        wheel = next(n for n in names if n.startswith("wheels/ecool_labs-") and n.endswith(".whl"))
        settings = json.loads(zf.read("bundle.json"))
    assert {"setup.sh", "run_autograder", "lab/exercises.py", "lab/master.ipynb"} <= names
    assert modes["setup.sh"] & 0o111 and modes["run_autograder"] & 0o111
    assert not any(n.startswith("lab/submissions/") for n in names)
    assert settings["lab"] == "thermostat" and settings["timeout"] == 20.0
    with zipfile.ZipFile(zipfile.Path(bundle_zip, wheel).open("rb")) as whl:
        assert "grader/autograder.py" in whl.namelist() and "ecool/thermostat.py" in whl.namelist()


def test_run_autograder_scores_like_local_grading_in_container_conditions(tmp_path, bundle_zip):
    root = _root(tmp_path, bundle_zip, {"whatever name.ipynb": LAB / "submissions" / "partial.ipynb"})
    manifest = root / "sandbox-tree" / ".grader-tree.json"
    if os.geteuid() == 0:         # what setup.sh does once: the chroot tree, reused per submission
        prepare(root)
        built = json.loads(manifest.read_text())
    res = _run_autograder(root)
    if os.geteuid() == 0:
        # rebuilt only if its sources changed meanwhile: in a fresh clone, tests running
        # beside this one write bytecode and numba's cache into the checkout's folders
        assert json.loads(manifest.read_text())["build"] == built["build"] \
            or not chroot_tree._current(built, walk=True), "the tree setup.sh built was rebuilt"
    assert res["score"] == pytest.approx(EXPECTED["partial"]["total"], abs=1e-4)
    assert sum(t["score"] for t in res["tests"]) == pytest.approx(res["score"], abs=1e-3)
    by_q = {}
    for t in res["tests"]:
        by_q.setdefault(t["name"].split(":")[0], []).append(t)
        assert set(t) >= {"name", "score", "max_score", "visibility", "output"}
    for q, tests in by_q.items():
        assert sum(t["score"] for t in tests) == pytest.approx(EXPECTED["partial"][q], abs=1e-3)
        assert [t["visibility"] for t in tests] == ["visible", "after_published"]
    assert res["execution_time"] > 0
    tier = "container" if os.geteuid() == 0 else None
    if tier:
        assert "(isolation: container)" in res["output"]
    assert oct((root / "source").stat().st_mode & 0o777) == ("0o700" if os.geteuid() == 0 else oct(0o755))


@pytest.mark.parametrize("notebooks, message", [
    ({}, "No notebook (.ipynb file) was found"),
    ({"a.ipynb": LAB / "submissions" / "correct.ipynb", "sub/b.ipynb": LAB / "submissions" / "partial.ipynb"},
     "holds 2 notebooks (a.ipynb, sub/b.ipynb); upload only the lab notebook"),
])
def test_none_or_several_notebooks_score_zero_with_a_message(tmp_path, bundle_zip, notebooks, message):
    root = _root(tmp_path, bundle_zip, notebooks)
    res = _run_autograder(root)
    assert res["score"] == 0.0 and message in res["output"] and res["tests"] == []


def test_a_broken_bundle_still_writes_results(tmp_path, bundle_zip):
    root = _root(tmp_path, bundle_zip, {"lab.ipynb": LAB / "submissions" / "correct.ipynb"})
    (root / "source" / "lab" / "exercises.py").write_text("raise RuntimeError('broken')\n")
    res = _run_autograder(root)
    assert res["score"] == 0.0 and "The autograder failed (AuthoringError" in res["output"]


def test_bundle_refuses_bad_input_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "badlab"
    bad.mkdir()
    (bad / "exercises.py").write_text("LAB = 3\n")
    assert main(["bundle", str(bad), "--out", str(tmp_path / "a.zip")]) == 2
    assert main(["bundle", "no_such_lab_here", "--out", str(tmp_path / "a.zip")]) == 2
    (tmp_path / "exists.zip").write_text("keep me")
    assert main(["bundle", str(LAB), "--out", str(tmp_path / "exists.zip")]) == 2
    assert (tmp_path / "exists.zip").read_text() == "keep me"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "must define LAB" in err[0] and "no lab 'no_such_lab_here'" in err[1]
    assert "already exists" in err[2]


def test_visibility_must_be_a_gradescope_value():
    with pytest.raises(AuthoringError, match="visibility must be one of visible, hidden, after_due_date"):
        Question("q1", function="f", points=1, reference=abs, public=[Case(1.0)], visibility="later")
