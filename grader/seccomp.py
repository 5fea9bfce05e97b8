"""Per-uid kernel state a sandbox could leave behind: the keyring, and a seccomp filter.

Every sandbox runs as the same user (``nobody``), and some kernel objects belong to a
user rather than to a process or a namespace: above all the *user keyring*, which
outlives every process of that user. One sandbox could store a later question group's
answers (or hidden inputs) there for the next grading of the same file. So the student
process, before any of its code runs,

1. joins a new, empty session keyring and clears the user keyrings it can reach
   (:func:`fresh_keyrings`), which breaks the channel between sandboxes that run one
   after the other even where seccomp is missing, and then
2. installs a seccomp filter (:func:`block_shared_kernel_objects`) under which the
   keyring calls (``add_key``, ``request_key``, ``keyctl``), inotify and fanotify
   (watching which shared files another sandbox reads), POSIX message queues,
   ``perf_event_open``, ``bpf`` and ``io_uring_setup`` fail with ``EPERM``.

The filter is a few classic-BPF instructions handed to ``prctl(PR_SET_SECCOMP)`` through
``ctypes`` (no compiled helper). It needs ``no_new_privs``, which the sandbox sets first.
A system call of a foreign ABI (32-bit calls on x86-64, the x32 ABI) is refused too, so
the numbers below cannot be side-stepped.
"""

import ctypes
import errno
import platform

__all__ = ["BLOCKED", "fresh_keyrings", "block_shared_kernel_objects", "filter_program"]

BLOCKED = ("add_key", "request_key", "keyctl", "inotify_init", "inotify_init1", "inotify_add_watch",
           "fanotify_init", "mq_open", "perf_event_open", "bpf", "io_uring_setup")
"""System calls refused inside the sandbox (those missing on an architecture are skipped)."""

# System call numbers and audit architecture (linux/audit.h) per machine.
_ARCH = {
    "x86_64": (0xC000003E, {"add_key": 248, "request_key": 249, "keyctl": 250, "inotify_init": 253,
                            "inotify_add_watch": 254, "inotify_init1": 294, "fanotify_init": 300,
                            "mq_open": 240, "perf_event_open": 298, "bpf": 321,
                            "io_uring_setup": 425}),
    "aarch64": (0xC00000B7, {"add_key": 217, "request_key": 218, "keyctl": 219, "inotify_init1": 26,
                             "inotify_add_watch": 27, "fanotify_init": 262, "mq_open": 180,
                             "perf_event_open": 241, "bpf": 280, "io_uring_setup": 425}),
}
_X32_BIT = 0x40000000          # x86-64 system calls of the x32 ABI carry this bit

PR_SET_SECCOMP = 22
SECCOMP_MODE_FILTER = 2
SECCOMP_RET_ALLOW = 0x7FFF0000
SECCOMP_RET_ERRNO = 0x00050000
SECCOMP_RET_KILL_PROCESS = 0x80000000
KEYCTL_JOIN_SESSION_KEYRING = 1
KEYCTL_CLEAR = 7
KEY_SPEC_USER_KEYRING = -4
KEY_SPEC_USER_SESSION_KEYRING = -5
# classic BPF opcodes
_LD_W_ABS, _JEQ_K, _JGE_K, _RET_K = 0x20, 0x15, 0x35, 0x06
_OFF_NR, _OFF_ARCH = 0, 4      # offsets in struct seccomp_data


class _Filter(ctypes.Structure):
    _fields_ = [("code", ctypes.c_ushort), ("jt", ctypes.c_ubyte), ("jf", ctypes.c_ubyte),
                ("k", ctypes.c_uint)]


class _Program(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.POINTER(_Filter))]


def _machine():
    return platform.machine()


def filter_program(machine=None):
    """Return the filter as a list of ``(code, jt, jf, k)`` instructions, or None.

    Parameters
    ----------
    machine : str, optional
        ``platform.machine()`` value; the running machine's by default.

    Returns
    -------
    list of tuple or None
        None on an architecture without a table here.
    """
    arch = _ARCH.get(machine or _machine())
    if arch is None:
        return None
    audit, numbers = arch
    blocked = [numbers[name] for name in BLOCKED if name in numbers]
    deny = SECCOMP_RET_ERRNO | errno.EPERM
    prog = [(_LD_W_ABS, 0, 0, _OFF_ARCH),
            (_JEQ_K, 1, 0, audit),                     # foreign ABI: kill
            (_RET_K, 0, 0, SECCOMP_RET_KILL_PROCESS),
            (_LD_W_ABS, 0, 0, _OFF_NR)]
    if audit == _ARCH["x86_64"][0]:
        prog.append((_JGE_K, len(blocked) + 1, 0, _X32_BIT))   # x32 ABI: deny
    for i, nr in enumerate(blocked):
        prog.append((_JEQ_K, len(blocked) - i, 0, nr))         # jump to the deny return
    prog += [(_RET_K, 0, 0, SECCOMP_RET_ALLOW), (_RET_K, 0, 0, deny)]
    return prog


def block_shared_kernel_objects(libc):
    """Install the seccomp filter in the calling process; return True when it holds.

    Parameters
    ----------
    libc : ctypes.CDLL
        The C library (``use_errno=True``).

    Returns
    -------
    bool
        False when the architecture has no table or the kernel refused the filter.
    """
    prog = filter_program()
    if prog is None:
        return False
    array = (_Filter * len(prog))(*[_Filter(*ins) for ins in prog])
    fprog = _Program(len(prog), array)
    return libc.prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, ctypes.byref(fprog), 0, 0) == 0


def fresh_keyrings(libc):
    """Join a new session keyring and clear the user keyrings; return what worked.

    Parameters
    ----------
    libc : ctypes.CDLL

    Returns
    -------
    dict
        ``{"session": bool, "user_cleared": bool}``.
    """
    arch = _ARCH.get(_machine())
    if arch is None:
        return {"session": False, "user_cleared": False}
    nr = arch[1]["keyctl"]
    session = libc.syscall(nr, KEYCTL_JOIN_SESSION_KEYRING, None) >= 0
    cleared = all([libc.syscall(nr, KEYCTL_CLEAR, ctypes.c_long(spec)) == 0
                   for spec in (KEY_SPEC_USER_KEYRING, KEY_SPEC_USER_SESSION_KEYRING)])
    return {"session": session, "user_cleared": cleared}

