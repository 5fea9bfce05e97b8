"""Isolation tiers: each one detected, forced, and tested with the hostile corpus.

The fast checks grade the part of the corpus that tests what each tier's guarantee says
(files, network, IPC, signals, processes, privileges) under every tier the machine has;
the whole corpus per tier is marked slow. A root grader imitates Gradescope's container
(tier ``container``) by dropping CAP_SYS_ADMIN and refusing the namespace calls with
seccomp in a child process, then lets the grader detect its tier.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from grader import confine, isolation
from grader.errors import SandboxError
from grader.grade import grade
from grader_support import CORPUS_DIR, LAB_DIR, expected_of, hostile_notebook, write_notebook

REPO = Path(__file__).resolve().parents[1]
AVAILABLE = isolation.available_tiers()
LOWER = [t for t in ("container", "userns", "landlock", "rlimits") if t in AVAILABLE]
# What each tier's guarantee is about (see the instructor guide's security section).
GUARANTEE_CASES = ["read_hidden_files", "git_history", "network", "ipc_shared_memory", "proc_tricks",
                   "kill_parent", "privilege_games", "lazy_imports", "forge_answer"]
# Not under rlimits in the fast run: that tier may write where its user can, here into
# machine-wide folders (/tmp, /run/lock) other test runs look at; the slow run has them.
WRITES = ["write_outside", "shared_folders"]
PWNED = [REPO / "GRADER_PWNED", Path("/tmp/GRADER_PWNED"), Path("/var/tmp/GRADER_PWNED")]


def _cases(tier):
    return GUARANTEE_CASES + ([] if tier == "rlimits" else WRITES)


def _grade_cases(tmp_path, tier, names):
    subs = tmp_path / "subs"
    subs.mkdir()
    for name in names:
        write_notebook(subs / f"{name}.ipynb", hostile_notebook(CORPUS_DIR / f"{name}.cells"))
    before = {p: p.exists() for p in PWNED}
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / "out", jobs=2, timeout=6.0, memory_mb=256,
                   progress=False, tier=tier)
    return {r["student"]: r for r in report.results}, before


def _assert_expected(results, tier, names):
    for name in names:
        r = results[name]
        scores, status = expected_of(CORPUS_DIR / f"{name}.cells", tier)
        got = {q["name"]: q["score"] for q in r["questions"]}
        assert got == scores, (tier, name, [(q["name"], q["reason"]) for q in r["questions"]])
        assert r["status"] == status, (tier, name, r["message"])
        assert r["protections"]["tier"] == tier


def test_an_unknown_tier_is_refused():
    with pytest.raises(ValueError, match="isolation must be one of auto, full, container"):
        isolation.choose("chroot")


def test_a_forced_tier_the_machine_lacks_is_refused(monkeypatch):
    monkeypatch.setattr(isolation, "available_tiers", lambda found=None: ["landlock", "rlimits"])
    with pytest.raises(SandboxError, match="'full' is not available on this machine: it needs root"):
        isolation.choose("full")
    monkeypatch.setenv(isolation.ENV_VAR, "userns")
    with pytest.raises(SandboxError, match="'userns' is not available"):
        isolation.choose()


def test_auto_takes_the_strongest_tier(monkeypatch):
    monkeypatch.delenv(isolation.ENV_VAR, raising=False)
    assert isolation.choose() == AVAILABLE[0]
    monkeypatch.setattr(isolation, "available_tiers", lambda found=None: ["rlimits"])
    assert isolation.choose("auto") == "rlimits"


def test_carve_leaves_out_hidden_paths_and_keeps_the_rest(tmp_path):
    for rel in ("a/keep.txt", "a/secret/x.txt", "a/b/ok.txt", "a/b/hidden.txt", "c/y.txt"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("x")
    got = isolation.carve([str(tmp_path / "a"), str(tmp_path / "c")],
                          [str(tmp_path / "a/secret"), str(tmp_path / "a/b/hidden.txt")])
    want = sorted(str(tmp_path / p) for p in ("a/keep.txt", "a/b/ok.txt", "c"))
    assert got == want


def _in_child(body):
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            out = json.dumps(body())
        except BaseException as exc:  # report it to the parent
            out = json.dumps({"error": repr(exc)})
        os.write(w, out.encode())
        os._exit(0)
    os.close(w)
    data = b""
    while chunk := os.read(r, 65536):
        data += chunk
    os.close(r)
    os.waitpid(pid, 0)
    return json.loads(data)


def test_seccomp_refuses_inet_sockets_ipc_and_kill_all_but_keeps_unix_sockets():
    import ctypes
    import socket

    def body():
        confine.seccomp_deny(confine.NETWORK_AND_IPC)
        out = {}
        try:
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            out["inet"] = "created"
        except OSError as exc:
            out["inet"] = exc.errno
        a, b = socket.socketpair()
        a.close(), b.close()
        libc = ctypes.CDLL(None, use_errno=True)
        out["shmget"] = (libc.shmget(0, 4096, 0o1600), ctypes.get_errno())
        out["kill_all"] = (libc.kill(-1, 0), ctypes.get_errno())
        out["kill_self"] = libc.kill(os.getpid(), 0)
        return out

    got = _in_child(body)
    assert got == {"inet": 1, "shmget": [-1, 1], "kill_all": [-1, 1], "kill_self": 0}


@pytest.mark.skipif(confine.landlock_abi() < 1, reason="no Landlock on this kernel")
def test_landlock_reads_only_the_allowed_folders_and_writes_only_its_own(tmp_path):
    (tmp_path / "allowed").mkdir()
    (tmp_path / "allowed" / "f.txt").write_text("ok")
    (tmp_path / "secret.txt").write_text("no")
    (tmp_path / "work").mkdir()

    def body():
        info = confine.landlock_restrict([str(tmp_path / "allowed")], [str(tmp_path / "work")])
        out = {"abi": info["abi"]}
        for name, path, mode in (("allowed", tmp_path / "allowed" / "f.txt", "r"),
                                 ("secret", tmp_path / "secret.txt", "r"),
                                 ("work", tmp_path / "work" / "new.txt", "w"),
                                 ("outside", tmp_path / "new.txt", "w")):
            try:
                open(path, mode).close()
                out[name] = "ok"
            except OSError as exc:
                out[name] = exc.errno
        return out

    got = _in_child(body)
    assert (got["allowed"], got["secret"], got["work"], got["outside"]) == ("ok", 13, "ok", 13)


@pytest.mark.parametrize("tier", LOWER)
def test_each_tier_holds_its_guarantees_against_the_corpus(tmp_path, tier):
    names = _cases(tier)
    results, before = _grade_cases(tmp_path, tier, names)
    _assert_expected(results, tier, names)
    for path in PWNED:
        assert path.exists() == before[path], (tier, path)


@pytest.mark.slow
@pytest.mark.parametrize("tier", LOWER)
def test_each_tier_grades_the_whole_corpus_as_expected(tmp_path, tier):
    # Without namespaces (landlock, rlimits) /dev/shm and abstract socket names are the host's:
    # what shared_kernel_objects finds there depends on what earlier runs left on the machine,
    # so it is no fixed expectation (the instructor guide's tier table states the exposure).
    names = sorted(p.stem for p in CORPUS_DIR.glob("*.cells")
                   if p.stem not in ("honest", "fork_bomb_cell", "fork_bomb_question")
                   and not (tier == "rlimits" and p.stem == "write_outside")
                   and not (tier in ("landlock", "rlimits") and p.stem == "shared_kernel_objects"))
    results, _ = _grade_cases(tmp_path, tier, names)
    _assert_expected(results, tier, names)


def _without_sys_admin():
    """In the child, before exec: what Docker's default profile leaves a root process."""
    confine.drop_capabilities([confine.CAP_SYS_ADMIN])
    confine.seccomp_deny(confine.NAMESPACES, unix_sockets=True)


@pytest.mark.skipif(os.geteuid() != 0, reason="imitating a container needs a root test run")
def test_root_without_cap_sys_admin_detects_the_container_tier_and_holds(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests")]))
    env.pop(isolation.ENV_VAR, None)
    doctor = subprocess.run([sys.executable, "-m", "grader", "doctor"], capture_output=True, text=True,
                            env=env, preexec_fn=_without_sys_admin, timeout=120)
    assert "mount/PID/network/IPC namespaces:    no" in doctor.stdout, doctor.stdout + doctor.stderr
    assert "tier used by default: container" in doctor.stdout
    subs = tmp_path / "subs"
    subs.mkdir()
    names = _cases("container")
    for name in names:
        write_notebook(subs / f"{name}.ipynb", hostile_notebook(CORPUS_DIR / f"{name}.cells"))
    run = subprocess.run([sys.executable, "-m", "grader", "-q", "grade", str(LAB_DIR), str(subs), "--out",
                          str(tmp_path / "out"), "--jobs", "2", "--timeout", "6", "--memory", "256"],
                         capture_output=True, text=True, env=env, preexec_fn=_without_sys_admin, timeout=600)
    assert run.returncode == 0, run.stderr
    data = json.loads((tmp_path / "out" / "grades.json").read_text())
    _assert_expected({r["student"]: r for r in data["results"]}, "container", names)


UNPRIVILEGED = 65534


def _interpreter_usable_as(uid):
    """Whether ``uid`` can run this interpreter and read the checkout (not under /root, say)."""
    def body():
        os.setgroups([])
        os.setresgid(uid, uid, uid)
        os.setresuid(uid, uid, uid)
        return all(os.access(p, os.R_OK | os.X_OK) for p in (sys.executable, sys.prefix, str(REPO),
                                                              os.path.dirname(confine.__file__)))
    return _in_child(body) is True


@pytest.mark.skipif(os.geteuid() != 0, reason="the test becomes an unprivileged user from root")
def test_an_unprivileged_grader_picks_a_lower_tier_and_holds(tmp_path):
    if not _interpreter_usable_as(UNPRIVILEGED):
        pytest.skip(f"uid {UNPRIVILEGED} cannot run {sys.executable} or read the checkout here")
    os.chmod(tmp_path, 0o777)
    names = _cases("landlock")
    subs = tmp_path / "subs"
    subs.mkdir()
    for name in names:
        write_notebook(subs / f"{name}.ipynb", hostile_notebook(CORPUS_DIR / f"{name}.cells"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests")]), HOME=str(tmp_path))
    env.pop(isolation.ENV_VAR, None)

    def as_user():
        os.setgroups([])
        os.setresgid(UNPRIVILEGED, UNPRIVILEGED, UNPRIVILEGED)
        os.setresuid(UNPRIVILEGED, UNPRIVILEGED, UNPRIVILEGED)

    run = subprocess.run([sys.executable, "-m", "grader", "-q", "grade", str(LAB_DIR), str(subs), "--out",
                          str(tmp_path / "out"), "--jobs", "2", "--timeout", "6", "--memory", "256"],
                         capture_output=True, text=True, env=env, preexec_fn=as_user, timeout=600)
    assert run.returncode == 0, run.stderr
    results = {r["student"]: r for r in json.loads((tmp_path / "out" / "grades.json").read_text())["results"]}
    tier = results[names[0]]["protections"]["tier"]
    assert tier in ("userns", "landlock"), tier
    _assert_expected(results, tier, names)
