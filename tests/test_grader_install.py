"""The handout's install cell (Colab, a fresh environment, JupyterLite) and its source."""

import json
import subprocess
import sys
import textwrap
import venv
from pathlib import Path

import pytest

from grader import assign as assign_module
from grader.assign import assign, install_cell
from grader.notebook import cell_source

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "01_thermostat"


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    return assign(str(LAB), out=tmp_path_factory.mktemp("handout"), install_from="git+https://h/x.git@v1")


def _run_cell(source, monkeypatch, *, platform="linux", grader_missing=False, calls=None):
    """Execute an install cell here, with pip replaced by a recorder (``calls``)."""
    calls = [] if calls is None else calls
    monkeypatch.setattr(subprocess, "run", lambda cmd, **kw: calls.append(cmd))
    monkeypatch.setattr(sys, "platform", platform)
    if grader_missing:
        monkeypatch.setitem(sys.modules, "grader", None)   # import grader -> ImportError
    exec(compile(source, "<install cell>", "exec"), {})
    return calls


def test_cell_does_nothing_where_the_package_is_installed(monkeypatch, capsys):
    assert _run_cell(cell_source(install_cell("git+https://h/x.git@v1")), monkeypatch) == []
    assert capsys.readouterr().out == ""


def test_cell_installs_from_the_instructors_source_when_missing(monkeypatch):
    src = cell_source(install_cell("git+https://h/x.git@v1"))
    calls = []
    with pytest.raises(ImportError):   # the recorder installs nothing, so the re-import fails
        calls = _run_cell(src, monkeypatch, grader_missing=True, calls=calls)
    assert calls == [[sys.executable, "-m", "pip", "install", "--quiet", "git+https://h/x.git@v1"]]


def test_cell_in_pyodide_says_what_runs_and_never_calls_pip(monkeypatch, capsys):
    src = cell_source(install_cell("https://h/ecool_labs-0.1.0-py3-none-any.whl"))
    assert _run_cell(src, monkeypatch, platform="emscripten") == []
    out = capsys.readouterr().out
    assert "JupyterLite" in out and "check() run in this browser tab" in out and "sandbox" in out
    with pytest.raises(ImportError):
        _run_cell(src, monkeypatch, platform="emscripten", grader_missing=True)


@pytest.mark.parametrize("bad", ["", "   ", "a\nb", None])
def test_install_source_must_be_one_requirement(bad):
    with pytest.raises(ValueError, match="install source must be one pip requirement"):
        install_cell(bad)


class _Dist:
    def __init__(self, text):
        self.text = text

    def read_text(self, name):
        return self.text if name == "direct_url.json" else None


@pytest.mark.parametrize("recorded, expected", [
    # PEP 610 examples: a git install pins the installed commit; an archive keeps its URL.
    ({"url": "https://h/x.git", "vcs_info": {"vcs": "git", "commit_id": "abc123"}},
     "git+https://h/x.git@abc123"),
    ({"url": "https://h/ecool_labs-0.1.0-py3-none-any.whl", "archive_info": {}},
     "https://h/ecool_labs-0.1.0-py3-none-any.whl"),
    ({"url": "file:///home/me/ecool%20labs", "dir_info": {"editable": True}}, "/home/me/ecool labs"),
])
def test_default_source_is_where_this_installation_came_from(monkeypatch, recorded, expected):
    # An egg-info folder of a checkout (no direct_url.json) comes first on the path.
    dists = [_Dist(None), _Dist(json.dumps(recorded))]
    monkeypatch.setattr(assign_module.importlib.metadata, "distributions", lambda name: iter(dists))
    assert assign_module.default_install_source() == expected


def test_assign_without_a_known_source_asks_for_one(monkeypatch, tmp_path):
    monkeypatch.setattr(assign_module, "default_install_source", lambda: None)
    with pytest.raises(ValueError, match="pass --install-from"):
        assign(str(LAB), out=tmp_path)


def test_handout_starts_with_the_install_cell_of_the_given_source(handout):
    first = json.loads(handout["notebook"].read_text())["cells"][0]
    assert first["metadata"]["tags"] == ["install"]
    assert "ECOOL_LABS_FROM = 'git+https://h/x.git@v1'" in cell_source(first)


def test_self_check_needs_no_subprocess(handout):
    """What Pyodide lacks (starting processes, rlimits) the self-check does not use."""
    script = textwrap.dedent(f"""
        import os, sys, subprocess, _posixsubprocess
        def refuse(*args, **kwargs):
            raise OSError("no processes here (as in Pyodide)")
        subprocess.Popen = _posixsubprocess.fork_exec = os.fork = os.posix_spawn = refuse
        sys.modules["resource"] = None
        os.chdir({str(handout['checks'].parent)!r})
        from grader import check
        def opening(T, T_low, T_high, psi):   # the lab's q1, eq. (2.3) written out
            return 0.0 if T <= T_low else psi if T >= T_high else psi * (T - T_low) / (T_high - T_low)
        GRADER_LAB = "thermostat"
        report = check("q1")
        print(report.questions[0]["status"], report.questions[0]["reason"])
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("passed 3 of 3"), done.stdout


@pytest.mark.slow
def test_install_cell_installs_the_package_into_a_fresh_environment(tmp_path):
    """Colab's situation: a Python without ecool-labs runs the handout's first cells."""
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    assert subprocess.run([python, "-c", "import grader"], capture_output=True).returncode != 0
    paths = assign(str(LAB), out=tmp_path / "handout", install_from=str(ROOT))
    cells = [cell_source(c) for c in json.loads(paths["notebook"].read_text())["cells"]
             if c["cell_type"] == "code"]
    script = "\n".join(cells[:2]) + '\nprint(check("q1").questions[0]["status"])\n'
    done = subprocess.run([python, "-c", script], capture_output=True, text=True, timeout=900,
                          cwd=paths["checks"].parent)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "installing ecool-labs from" in done.stdout and done.stdout.rstrip().endswith("missing")
    assert subprocess.run([python, "-c", "import ecool, grader, control"]).returncode == 0
