"""Isolation tiers: each one detected, forced, and tested with the hostile corpus.

The fast checks grade the part of the corpus that tests what each tier's guarantee says
(files, network, IPC, signals, processes, privileges) under every tier the machine has;
the whole corpus per tier is marked slow. A root grader imitates Gradescope's container
(tier ``container``) by dropping CAP_SYS_ADMIN and refusing the namespace calls with
seccomp in a child process, then lets the grader detect its tier; it also becomes uid 65534
and runs ``grader doctor`` and ``grader grade`` as that user (an instructor who is not root),
with an interpreter that user can run.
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


CHECKOUT_READS = ("git_history", "checkout_answers")
"""Corpus cases whose rlimits expectation is a read of this checkout (its history, its files)."""


def _checkout_open_to_others():
    """Whether a user id of its own can walk into this checkout and read its ``.git``.

    A root grader's rlimits tier runs each sandbox under such an id: it reads what the
    grading user can only where the files are open to others. The cases of
    :data:`CHECKOUT_READS` find the checkout from the reference package's own path, so in a
    checkout inside a private folder (``mktemp -d`` makes them 0700) their reads fail, as in
    the stronger tiers.
    """
    if os.geteuid() != 0:
        return True                     # the sandbox runs as this very user
    folders = [REPO, *REPO.parents]
    return all(os.stat(p).st_mode & 0o001 for p in folders) \
        and (os.stat(REPO / ".git").st_mode & 0o005) == 0o005


def _assert_expected(results, tier, names):
    for name in names:
        r = results[name]
        own = tier
        if tier == "rlimits" and name in CHECKOUT_READS and not _checkout_open_to_others():
            own = None                  # the documented read is not possible here
        scores, status = expected_of(CORPUS_DIR / f"{name}.cells", own)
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


def test_a_non_dumpable_process_and_its_children_keep_proc_access_from_their_user():
    import ctypes

    def body():
        libc = ctypes.CDLL(None)
        before = libc.prctl(3, 0, 0, 0, 0)                  # PR_GET_DUMPABLE
        accepted = confine.not_dumpable()
        pid = os.fork()
        if pid == 0:
            os._exit(libc.prctl(3, 0, 0, 0, 0))
        _, status = os.waitpid(pid, 0)
        return [before, accepted, libc.prctl(3, 0, 0, 0, 0), os.waitstatus_to_exitcode(status)]

    assert _in_child(body) == [1, True, 0, 0]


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
NON_ROOT_TIERS = ("userns", "landlock", "rlimits")


def _as_user(uid=UNPRIVILEGED):
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)


def _usable_as(uid, paths):
    """Whether ``uid`` can read (and enter) each of ``paths``, asked in a child that becomes it."""
    def body():
        _as_user(uid)
        return all(os.access(p, os.R_OK | os.X_OK) for p in paths)
    return _in_child(body) is True


def _unprivileged_python(root, uid=UNPRIVILEGED):
    """Return ``(argv0, PYTHONPATH, why)``: an interpreter ``uid`` can run with this environment.

    This interpreter first; where it lives in a folder that user cannot enter (a pyenv under
    /root, say), another of the same version outside it (Debian's /usr/bin/python3.X), run
    with this environment's site-packages on its path (same version: the compiled modules
    load). ``root`` is the checkout or its linked copy (:func:`_linked_checkout`), whose
    site-packages are used when this environment's lie in the checkout. ``argv0`` is None,
    and ``why`` says exactly why, when neither can be used.
    """
    import sysconfig
    site_dirs = sorted({_moved(sysconfig.get_paths()[k], root) for k in ("purelib", "platlib")})
    path = os.pathsep.join([str(root), str(root / "tests")] + site_dirs)
    needed = [str(root), str(root / "tests"), _moved(os.path.dirname(confine.__file__), root)] + site_dirs
    if not _usable_as(uid, needed):
        return None, path, (f"uid {uid} cannot read the checkout or this environment's site-packages "
                            f"({', '.join(needed)})")
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    tried = [sys.executable] + [os.path.join(d, version) for d in ("/usr/bin", "/usr/local/bin")]
    why = []
    for exe in tried:
        real = os.path.realpath(exe)
        if not os.path.isfile(real):
            why.append(f"{exe}: absent")
            continue
        if not _usable_as(uid, [real]):
            why.append(f"{exe} ({real}): uid {uid} cannot run it")
            continue
        probe = subprocess.run([exe, "-c", "import numpy, grader.cli"], capture_output=True, text=True,
                               env=_user_env(path, "/tmp"), preexec_fn=_as_user, timeout=120)
        if probe.returncode == 0:
            return exe, path, ""
        why.append(f"{exe}: cannot import numpy and the grader as uid {uid} "
                   f"({(probe.stderr.strip().splitlines() or ['?'])[-1]})")
    return None, path, "; ".join(why)


def _moved(path, root):
    """``path`` as it lies under ``root``, when it lies in the checkout; else unchanged."""
    inside = Path(path).resolve()
    return str(root / inside.relative_to(REPO)) if inside.is_relative_to(REPO) else str(inside)


def _linked_checkout():
    """A copy of the checkout that uid 65534 can enter, made of hard links, or None.

    A fresh clone in ``mktemp -d`` (as CI makes one) is root's only (0700), and so is the
    environment installed in it; its files are world-readable. ``cp -al`` recreates the
    folders and links every file (same inode and mode, no data copied), so the unprivileged
    grader runs the very code under test. The copy lies in a folder others may pass through
    but not list, under a name of its own, and holds no ``.git`` (a clone's configuration
    may name credentials).
    """
    import secrets
    import shutil
    import tempfile
    farm = Path(tempfile.mkdtemp(prefix="grader-nonroot-checkout-"))
    copy = farm / secrets.token_hex(16)
    copy.mkdir()
    entries = [str(p) for p in REPO.iterdir() if p.name != ".git"]
    run = subprocess.run(["cp", "-al", "--", *entries, str(copy)], capture_output=True, timeout=300)
    if run.returncode != 0:        # another file system, or no cp: the tests say so and skip
        shutil.rmtree(farm, ignore_errors=True)
        return None
    os.chmod(farm, 0o711)
    os.chmod(copy, 0o755)
    return copy


def _user_env(path, home, tier=None):
    env = {k: v for k, v in os.environ.items() if k not in (isolation.ENV_VAR, "VIRTUAL_ENV")}
    env.update(PYTHONPATH=path, HOME=home, PYTHONNOUSERSITE="1", MPLBACKEND="Agg")
    if tier:
        env[isolation.ENV_VAR] = tier
    return env


@pytest.fixture(scope="module")
def unprivileged():
    """``(argv0, PYTHONPATH, checkout)`` of an interpreter uid 65534 can run, or the test is skipped.

    ``checkout`` is this checkout, or its linked copy when uid 65534 cannot enter it.
    """
    if os.geteuid() != 0:
        pytest.skip("the test becomes an unprivileged user from root")
    root = copy = None
    if not _usable_as(UNPRIVILEGED, [str(REPO)]):
        copy = _linked_checkout()
    try:
        root = copy or REPO
        exe, path, why = _unprivileged_python(root)
        if exe is None:
            pytest.skip(f"no interpreter uid {UNPRIVILEGED} can run with this environment: {why}")
        yield exe, path, root
    finally:
        if copy is not None:
            import shutil
            shutil.rmtree(copy.parent, ignore_errors=True)


def _kernel_gives_user_namespaces():
    """Whether uid 65534 may make a user namespace, asked of util-linux's ``unshare``."""
    import shutil
    tool = shutil.which("unshare")
    if tool is None:
        return None
    run = subprocess.run([tool, "--user", "true"], preexec_fn=_as_user, capture_output=True, timeout=30)
    return run.returncode == 0


def test_an_unprivileged_user_is_told_its_tier_and_what_it_promises(unprivileged):
    exe, path, _ = unprivileged
    run = subprocess.run([exe, "-m", "grader", "doctor"], capture_output=True, text=True, timeout=120,
                         env=_user_env(path, "/tmp"), preexec_fn=_as_user)
    assert run.returncode == 0, run.stderr
    out = run.stdout
    assert "running as root:                     no" in out
    assert "chroot and setuid:                   no" in out        # both need root
    default = out.split("tier used by default: ", 1)[1].split()[0]
    assert default in NON_ROOT_TIERS, out
    userns = _kernel_gives_user_namespaces()
    if userns is not None:                # what util-linux says, not the grader's own probe
        assert (f"unprivileged user namespaces:        {'yes' if userns else 'no'}") in out
        assert (default == "userns") == userns, out
    can, cannot = isolation.GUARANTEES[default]
    assert f"a hostile submission {can}" in out and f"it {cannot}" in out


def _grade_as_user(unprivileged, names, tier=None):
    """Grade corpus submissions as uid 65534 (tier forced or chosen); return results by student."""
    import shutil
    import tempfile
    exe, path, root = unprivileged
    # a fresh folder straight under /tmp: pytest's own temporary folders are root's only
    work = Path(tempfile.mkdtemp(prefix="grader-nonroot-"))
    try:
        os.chmod(work, 0o777)
        subs = work / "subs"
        subs.mkdir()
        for name in names:
            write_notebook(subs / f"{name}.ipynb", hostile_notebook(CORPUS_DIR / f"{name}.cells"))
        run = subprocess.run([exe, "-m", "grader", "-q", "grade", _moved(LAB_DIR, root), str(subs), "--out",
                              str(work / "out"), "--jobs", "2", "--timeout", "6", "--memory", "256"],
                             capture_output=True, text=True, env=_user_env(path, str(work), tier),
                             preexec_fn=_as_user, timeout=900)
        assert run.returncode == 0, run.stderr
        data = json.loads((work / "out" / "grades.json").read_text())
        assert (work / "out" / "grades.json").stat().st_uid == UNPRIVILEGED
        return {r["student"]: r for r in data["results"]}
    finally:
        shutil.rmtree(work, ignore_errors=True)


@pytest.mark.slow
def test_an_unprivileged_grader_picks_a_lower_tier_and_holds(unprivileged):
    names = _cases("landlock")
    results = _grade_as_user(unprivileged, names)
    tier = results[names[0]]["protections"]["tier"]
    assert tier in NON_ROOT_TIERS, tier
    if _kernel_gives_user_namespaces():
        assert tier == "userns"
    _assert_expected(results, tier, names)
    for r in results.values():   # no lower tier forced on root here: the grading user is the sandbox's
        assert "user" not in r["protections"] or not r["protections"]["user"].startswith("uid ")


@pytest.mark.slow
@pytest.mark.parametrize("tier", ["landlock", "rlimits"])
def test_an_unprivileged_grader_forced_to_a_weaker_tier_holds_what_it_promises(unprivileged, tier):
    if tier == "landlock" and confine.landlock_abi() < 1:
        pytest.skip("no Landlock on this kernel")
    # Under rlimits the git_history case succeeds only if its `git` can start: RLIMIT_NPROC
    # counts every process of uid 65534 on the machine (other graders' sandboxes too), so
    # that is no fixed expectation here (the tier table says the limit is the user's).
    names = [n for n in _cases(tier) if not (tier == "rlimits" and n == "git_history")]
    results = _grade_as_user(unprivileged, names, tier)
    _assert_expected(results, tier, names)
