"""Isolation tiers: what confines the student process, chosen from what the machine allows.

=============  ===============================================  =====================================
tier           when                                             what confines the student
=============  ===============================================  =====================================
``full``       root with CAP_SYS_ADMIN (a bare Linux machine)   network, mount, PID and IPC
                                                                namespaces, allow-listed read-only
                                                                root, ``nobody``, limits
``container``  root without CAP_SYS_ADMIN (Gradescope, Docker   ``chroot`` into a hard-link tree of
               default seccomp: no ``mount``, no ``unshare``)   the allow list, a user id of its own,
                                                                seccomp, limits
``userns``     not root, unprivileged user namespaces allowed   the ``full`` set up inside a user
                                                                namespace, no capabilities, seccomp
``landlock``   not root, Linux >= 5.13                          Landlock (read the allow list, write
                                                                the working folder, no TCP, no
                                                                signals out), seccomp, limits
``rlimits``    anything else                                    resource limits and seccomp only
=============  ===============================================  =====================================

In every tier the scores are computed in the trusted parent and hidden cases never leave
it, so forging a score is impossible even where reading files is not.
``GRADER_ISOLATION`` (or ``grader grade --isolation``) forces a tier, so tests and CI run
each of them; a forced tier the machine cannot give is refused before anything runs.

The hooks below are called by :mod:`grader.sandbox` (supervisor and student process) and
:mod:`grader.forkserver` (once per batch); with no tier in the configuration they do
nothing.
"""

import ctypes
import logging
import os
import shutil
import signal
import subprocess
import tempfile

from . import chroot_tree, confine
from .errors import SandboxError

__all__ = ["TIERS", "ENV_VAR", "GUARANTEES", "confines_writes", "probe", "available_tiers", "choose", "doctor_report",
           "enter", "workdir", "describe", "confine_root", "confine_student", "sweep",
           "prepare_server", "cleanup_server", "carve"]

log = logging.getLogger(__name__)
TIERS = ("full", "container", "userns", "landlock", "rlimits")
ENV_VAR = "GRADER_ISOLATION"
CLONE_NEWUSER = 0x10000000
FULL_FLAGS = 0x00020000 | 0x08000000 | 0x20000000 | 0x40000000      # NEWNS | NEWIPC | NEWPID | NEWNET
UID_BASE = 2_000_000
"""Sandbox user ids in the container tier are UID_BASE + the supervisor's pid: distinct for
every sandbox alive at the same time, and outside any range a system gives its users."""
UID_SPAN = 4_000_000

GUARANTEES = {
    "full": ("can: use CPU, memory, processes and files up to its limits, read the system and "
             "the interpreter's packages", "cannot: read the lab, the master, the grader, other "
             "submissions or the outputs (absent from its file tree); write outside its private "
             "/tmp; reach the network; see or signal the grader's processes; leave anything for "
             "the next sandbox (private /tmp, IPC namespace, read-only shared folders)"),
    "container": ("can: use CPU, memory, processes and files up to its limits, read the "
                  "interpreter's packages and shared libraries linked into its tree",
                  "cannot: read the lab, the master, the grader, other submissions or the outputs "
                  "(not in its chroot tree); write anything but its own working folder; open a "
                  "network socket, System V IPC or the keyring (seccomp); ptrace; signal another "
                  "sandbox (a user id of its own; its processes are killed when it ends)"),
    "userns": ("can: use CPU, memory and files up to its limits, read the system and the "
               "interpreter's packages", "cannot: read the lab, the master, the grader, other "
               "submissions or the outputs; write outside its private /tmp; reach the network; "
               "see or signal the grader (own PID namespace); hold any capability. Not enforced: "
               "the process limit counts the grading user's processes"),
    "landlock": ("can: read the system folders and the interpreter's packages, use CPU, memory "
                 "and files up to its limits, list the grader's process ids", "cannot: read the "
                 "lab, the master, the grader, other submissions or the outputs; write outside its "
                 "working folder; open a TCP, UDP or raw socket; signal processes outside its "
                 "sandbox (Landlock ABI >= 6); ptrace; use System V IPC or the keyring. Runs as the "
                 "grading user: a process it detaches with setsid may outlive it until its CPU limit"),
    "rlimits": ("can: READ EVERY FILE THE GRADING USER CAN (the lab, the master, other submissions), "
                "write where that user can, signal that user's processes", "cannot: exceed its "
                "CPU, memory, file-size and descriptor limits; open a network socket, System V IPC "
                "or the keyring, or ptrace (seccomp, where the machine has it); reach the grader's "
                "memory or pipes through /proc (non-dumpable); forge a score (it is computed in the "
                "parent); see hidden inputs before its public answers"),
}
"""What a hostile submission can and cannot do in each tier (the instructor guide says the same)."""


def confines_writes(tier):
    """True when a sandbox of ``tier`` cannot write the grading user's files.

    Only then may trusted work that reads files (the lab's master) run beside sandboxes:
    under ``rlimits``, or with no isolation (``None``), a notebook could rewrite what it reads.
    """
    return tier is not None and tier != "rlimits"

_SERVER = {}


def _fork_probe(body):
    """Run ``body()`` in a forked child; return True when it returned without raising."""
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            body()
            code = 0
        except BaseException:
            pass
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status) == 0


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _unshare(flags):
    if _libc().unshare(ctypes.c_int(flags)) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))


def _enter_user_namespace(flags=0):
    uid, gid = os.geteuid(), os.getegid()
    # A non-dumpable process (the fork server's children, see confine.not_dumpable) cannot
    # write its own uid_map (root owns its /proc entries). Who enters a user namespace is a
    # probe or a supervisor whose sandbox gets PID and mount namespaces of its own: no other
    # sandbox can see it.
    _libc().prctl(confine.PR_SET_DUMPABLE, 1, 0, 0, 0)
    _unshare(CLONE_NEWUSER | flags)
    with open("/proc/self/setgroups", "w") as fh:
        fh.write("deny")
    with open("/proc/self/uid_map", "w") as fh:
        fh.write(f"0 {uid} 1")
    with open("/proc/self/gid_map", "w") as fh:
        fh.write(f"0 {gid} 1")


def _probe_userns():
    _enter_user_namespace()
    _unshare(FULL_FLAGS)


def _probe_container():
    os.chroot("/")
    os.setresgid(UID_BASE, UID_BASE, UID_BASE)
    os.setresuid(UID_BASE, UID_BASE, UID_BASE)


def _probe_seccomp():
    confine.seccomp_deny(confine.NETWORK_AND_IPC)


def probe():
    """Return what this machine gives, each probed in a forked child.

    Returns
    -------
    dict
        ``root``, ``namespaces`` (mount/PID/network/IPC), ``chroot_setuid``,
        ``user_namespaces``, ``landlock_abi`` (0: none), ``seccomp``.
    """
    root = os.geteuid() == 0
    return {"root": root,
            "namespaces": root and _fork_probe(lambda: _unshare(FULL_FLAGS)),
            "chroot_setuid": root and _fork_probe(_probe_container),
            "user_namespaces": _fork_probe(_probe_userns),
            "landlock_abi": confine.landlock_abi(),
            "seccomp": _fork_probe(_probe_seccomp)}


def available_tiers(found=None):
    """Return the tiers this machine can give, strongest first.

    Parameters
    ----------
    found : dict, optional
        A :func:`probe` result (probed now by default).

    Returns
    -------
    list of str
    """
    found = probe() if found is None else found
    ok = {"full": found["namespaces"], "container": found["chroot_setuid"],
          "userns": found["user_namespaces"], "landlock": found["landlock_abi"] >= 1, "rlimits": True}
    return [t for t in TIERS if ok[t]]


def choose(requested=None):
    """Return the tier to grade under: ``requested``, else ``$GRADER_ISOLATION``, else the strongest.

    Parameters
    ----------
    requested : str, optional
        One of ``TIERS``, or ``"auto"``.

    Raises
    ------
    ValueError
        For an unknown name.
    SandboxError
        When a forced tier is not available here (naming what it needs).
    """
    name = requested or os.environ.get(ENV_VAR) or "auto"
    if name != "auto" and name not in TIERS:
        raise ValueError(f"isolation must be one of auto, {', '.join(TIERS)}; got {name!r}")
    tiers = available_tiers()
    if name == "auto":
        name = tiers[0]
        if name == "rlimits":
            log.warning("isolation tier 'rlimits': student code can read every file this user can "
                        "(the lab, the master, other submissions); grade as root or where user "
                        "namespaces or Landlock are available")
        return name
    if name not in tiers:
        need = {"full": "root with CAP_SYS_ADMIN", "container": "root allowed to chroot and setuid",
                "userns": "unprivileged user namespaces", "landlock": "Linux >= 5.13 with Landlock"}
        raise SandboxError(f"isolation tier {name!r} is not available on this machine: it needs "
                           f"{need[name]} (available: {', '.join(tiers)})")
    return name


def doctor_report(found=None):
    """Return the lines of ``grader doctor``: each protection, and what each tier guarantees.

    Parameters
    ----------
    found : dict, optional
        A :func:`probe` result.

    Returns
    -------
    list of str
    """
    found = probe() if found is None else found
    tiers = available_tiers(found)
    yes = {True: "yes", False: "no"}
    abi = found["landlock_abi"]
    lines = [f"running as root:                     {yes[found['root']]}",
             f"mount/PID/network/IPC namespaces:    {yes[found['namespaces']]}",
             f"chroot and setuid:                   {yes[found['chroot_setuid']]}",
             f"unprivileged user namespaces:        {yes[found['user_namespaces']]}",
             f"Landlock:                            {f'yes, ABI {abi}' if abi else 'no'}"
             + (" (TCP rules)" if abi >= 4 else "") + (" (signal scoping)" if abi >= 6 else ""),
             f"seccomp filters:                     {yes[found['seccomp']]}",
             f"tiers available: {', '.join(tiers)}",
             f"tier used by default: {tiers[0]}" + (f" (forced by {ENV_VAR}={os.environ[ENV_VAR]})"
                                                    if os.environ.get(ENV_VAR) else "")]
    can, cannot = GUARANTEES[tiers[0]]
    lines += [f"  a hostile submission {can}", f"  it {cannot}"]
    return lines


# ------------------------------------------------------------------ supervisor side hooks
def enter(cfg):
    """Supervisor, before the namespaces: enter a user namespace (userns) or pick a user id.

    The tier and the tree come from the fork server (:func:`prepare_server`), whose state
    every supervisor inherits.
    """
    tier = cfg["tier"] = _SERVER.get("tier")
    if tier is None:
        return
    if tier == "userns":
        _enter_user_namespace()
        cfg["drop"] = False                # only our own uid is mapped: capabilities go instead
    elif tier == "container":
        cfg["isolate"], cfg["drop"] = False, False       # confine_root does both
        cfg["uid"] = UID_BASE + os.getpid() % UID_SPAN
        cfg["tree"] = _SERVER["tree"]
    elif tier in ("landlock", "rlimits"):
        cfg["isolate"], cfg["drop"] = False, False
        if os.geteuid() == 0:
            # a lower tier forced on a root grader (tests, CI): run as a user id of its own,
            # as these tiers assume an ordinary grading user, never as root without capabilities
            # (whose kill(-1) would reach every root process of the machine)
            cfg["uid"] = UID_BASE + os.getpid() % UID_SPAN


def workdir(cfg):
    """Supervisor: the working folder of a container sandbox (inside the tree), else None."""
    if cfg.get("tier") in ("landlock", "rlimits") and "uid" in cfg:
        path = tempfile.mkdtemp(prefix="grader-sandbox-")
        os.chown(path, cfg["uid"], cfg["uid"])
        return path
    if cfg.get("tier") != "container":
        return None
    root = cfg["tree"]
    inside = f"{chroot_tree.WORK_FOLDER}/w{os.getpid()}"
    path = root + inside
    shutil.rmtree(path, ignore_errors=True)       # left by a supervisor of the same pid that died
    os.mkdir(path, 0o700)
    os.chown(path, cfg["uid"], cfg["uid"])
    cfg["inside"] = inside
    return path


def describe(cfg):
    """Supervisor: what to add to the sandbox's ``protections`` record."""
    tier = cfg.get("tier")
    if tier is None:
        return {}
    out = {"tier": tier}
    if tier == "container":
        out.update(user=f"uid {cfg['uid']}", root="chroot tree", seccomp=True)
    elif tier == "userns":
        out.update(user="own user namespace, no capabilities", seccomp=True)
    elif tier in ("landlock", "rlimits"):
        out.update(seccomp=True, landlock=tier == "landlock")
        if "uid" in cfg:
            out["user"] = f"uid {cfg['uid']}"
    return out


def sweep(cfg):
    """Supervisor, after the student exited: kill every process left under its user id."""
    if "uid" not in cfg:
        return
    pid = os.fork()
    if pid == 0:
        try:
            os.setresgid(cfg["uid"], cfg["uid"], cfg["uid"])
            os.setresuid(cfg["uid"], cfg["uid"], cfg["uid"])
            os.kill(-1, signal.SIGKILL)    # as that user: reaches only its own processes
        finally:
            os._exit(0)
    os.waitpid(pid, 0)


# ------------------------------------------------------------------ student side hooks
def confine_root(cfg, path):
    """Student process, still root: chroot and change user (container). Return its folder."""
    if "uid" not in cfg:
        return path
    if cfg["tier"] == "container":
        os.chroot(cfg["tree"])
        os.chdir("/")
    uid = cfg["uid"]
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    return cfg.get("inside", path)


def carve(paths, hidden):
    """Return folders covering ``paths`` except every hidden path below them.

    A folder that holds a hidden path is replaced by its other entries, recursively;
    symbolic links met while carving are left out (they would point elsewhere).

    Parameters
    ----------
    paths : iterable of str
    hidden : iterable of str

    Returns
    -------
    list of str
    """
    hidden = [os.path.realpath(h) for h in hidden]
    out = []

    def walk(path, inner):
        if any(path == h or path.startswith(h.rstrip("/") + "/") for h in inner):
            return
        below = [h for h in inner if h.startswith(path.rstrip("/") + "/")]
        if not below or not os.path.isdir(path):
            out.append(path)
            return
        try:
            entries = list(os.scandir(path))
        except OSError:
            return
        for entry in entries:
            if not entry.is_symlink():
                walk(entry.path, below)

    for p in paths:
        if os.path.exists(p):
            walk(os.path.realpath(p), hidden)
    return sorted(set(out))


def confine_student(cfg, path):
    """Student process, after the limits and the privilege drop: capabilities, Landlock, seccomp."""
    tier = cfg.get("tier")
    if tier in (None, "full"):
        return
    if tier == "userns":
        confine.drop_capabilities()     # root of its own user namespace: an ordinary user
    if tier == "landlock":
        from .sandbox import allow_list
        # /proc stays readable (programs list it); another process's memory, descriptors,
        # environment and folders need ptrace access, which Landlock refuses across domains
        confine.landlock_restrict(carve(allow_list(), cfg["hide"]) + ["/proc"], [path], ["/dev/null"])
    confine.seccomp_deny(confine.NETWORK_AND_IPC)


# ------------------------------------------------------------------ fork server hooks
def prepare_server(config):
    """Fork server, after preloading: build the chroot tree of the container tier.

    Parameters
    ----------
    config : dict
        The server's configuration (``tier``, ``hide``; ``tree`` to use a kept tree,
        :func:`grader.chroot_tree.kept_tree`, else the batch's tree in ``scratch``, the
        folder its grader removes; see :func:`grader.chroot_tree.batch_root`).

    Returns
    -------
    dict or None
        The tree's description (``root``, ``files``, ``reused``).
    """
    _SERVER["tier"] = config.get("tier")
    if _SERVER["tier"] == "landlock":
        from .sandbox import allow_list
        allow_list()              # computed once here, inherited by every sandbox
    if _SERVER["tier"] != "container":
        return None
    batch = chroot_tree.batch_root(config["scratch"])        # maybe begun by the grader
    if config.get("tree"):            # the parent's GRADER_TREE (see ForkServer)
        # its lock is held until the server exits (a sandbox closes its copy)
        info = chroot_tree.kept_tree(config["tree"], config.get("hide", ()), spare=batch)
    else:
        info = chroot_tree.build_tree(batch, config.get("hide", ()), fresh=True)
    if info["root"] == batch:
        _SERVER["temp"] = os.path.dirname(batch)
    _SERVER["tree"] = info["root"]
    return info


def cleanup_server():
    """Fork server, when it stops: remove a temporary tree."""
    temp = _SERVER.pop("temp", None)
    if temp:
        # rm walks the tree's 30,000-odd links in C, in about half the time of shutil's
        # walk: the grader waits for it before it exits
        try:
            subprocess.run(["rm", "-rf", "--one-file-system", "--", temp], check=False,
                           stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            pass
        shutil.rmtree(temp, ignore_errors=True)          # what rm left, or all without rm
