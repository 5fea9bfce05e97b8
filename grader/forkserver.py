"""The trusted fork server: import heavy modules once, fork one sandbox per request.

The grader's main process starts the server with ``python -m grader.forkserver``; the
server never sees a lab definition, a solution or a hidden case (it only receives file
descriptors and limits), so nothing secret can be inherited by a sandbox. Per request it
forks a supervisor (see :mod:`grader.sandbox`). The parent then talks to the student
process directly through pipes and enforces every wall-clock deadline.
"""

import glob
import json
import logging
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import weakref

from .errors import ProtocolError, SandboxError
from .protocol import MAX_TOKENS, decode_message, encode_message

__all__ = ["ForkServer", "Sandbox", "SandboxTimeout", "SandboxCrash", "main"]

log = logging.getLogger(__name__)
MAX_LINE = 64 * 1024 * 1024
START_TIMEOUT = 300.0
THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1"}
SERVER_ENV = {"PATH": "/usr/local/bin:/usr/bin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
              **THREAD_ENV}
"""The fork server's whole environment (plus ``MPLCONFIGDIR``, ``PYTHONPATH`` and
:data:`PASSED_ENV`). It is exec'd with nothing else of the grader's: every sandbox is a
fork of it, and its initial environment block stays readable in each (``/proc/self/environ``,
or the top of the stack), whatever Python's ``os.environ`` is later set to."""
PASSED_ENV = ("LD_LIBRARY_PATH",)
"""Variables of the grader's environment the server keeps (where shared libraries are)."""


class SandboxTimeout(Exception):
    """The sandbox did not answer before the deadline."""


class SandboxCrash(Exception):
    """The sandbox closed its channel (it exited or was killed)."""


class Sandbox:
    """Parent-side handle of one running sandbox.

    Attributes
    ----------
    pid : int
        Student process id (in the grader's PID namespace).
    protections : dict
        What isolation the supervisor obtained (network, pid, mounts, user).
    exit_code, cpu_s : int, float or None
        After ``close()``: how the student process ended, and the CPU seconds it and its
        supervisor used (None when the supervisor did not say).
    """

    def __init__(self, req_w, resp_r, ctrl_w, status_r):
        self.req_w, self.resp_r, self.ctrl_w, self.status_r = req_w, resp_r, ctrl_w, status_r
        self.buf, self.scanned, self.tokens = bytearray(), 0, 0
        self._released, self._kill_lock = False, threading.Lock()   # see kill()
        self.exit_code = self.cpu_s = None
        os.set_blocking(req_w, False)
        os.set_blocking(resp_r, False)
        started = self._status_line(time.monotonic() + 30.0)
        if started is None or "pid" not in started:
            self.close()
            raise SandboxError("the sandbox supervisor did not start")
        self.pid, self.protections = started["pid"], started["protections"]

    def _status_line(self, deadline):
        data = b""
        while not data.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.status_r], [], [], left)[0]:
                return None
            chunk = os.read(self.status_r, 4096)
            if not chunk:
                return None
            data += chunk
        try:     # one line of the supervisor; anything else (a forged write) is no status
            line = json.loads(data)
        except ValueError:
            return None
        return line if isinstance(line, dict) else None

    def send(self, message, deadline):
        """Write one message; raise :class:`SandboxTimeout` or :class:`SandboxCrash`."""
        data = encode_message(message)
        while data:
            left = deadline - time.monotonic()
            if left <= 0:
                raise SandboxTimeout()
            if not select.select([], [self.req_w], [], left)[1]:
                continue
            try:
                n = os.write(self.req_w, data)
            except (BrokenPipeError, OSError):
                raise SandboxCrash() from None
            data = data[n:]

    def recv(self, deadline):
        """Read one message strictly; raise Timeout, Crash or :class:`~grader.errors.ProtocolError`.

        A line is refused as soon as it exceeds ``MAX_LINE`` bytes or holds more than
        ``grader.protocol.MAX_TOKENS`` JSON values, before it is parsed; only the
        bytes that arrived since the last read are scanned.
        """
        while True:
            end = self.buf.find(b"\n", self.scanned)
            if end >= 0:
                break
            self.tokens += _tokens(self.buf, self.scanned)
            self.scanned = len(self.buf)
            if self.scanned > MAX_LINE:
                raise ProtocolError(f"a message longer than {MAX_LINE} bytes")
            if self.tokens > MAX_TOKENS:
                raise ProtocolError(f"a message holding more than {MAX_TOKENS} JSON values")
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.resp_r], [], [], left)[0]:
                raise SandboxTimeout()
            try:
                chunk = os.read(self.resp_r, 1 << 20)
            except OSError:
                raise SandboxCrash() from None
            if not chunk:
                raise SandboxCrash()
            self.buf += chunk
        line = bytes(self.buf[:end])
        del self.buf[:end + 1]
        self.scanned, self.tokens = 0, 0
        return decode_message(line)

    def close(self):
        """Kill the student process (and its PID namespace) and release the pipes."""
        for fd in (self.req_w, self.resp_r):
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            os.write(self.ctrl_w, b"k")
        except OSError:
            pass
        done = self._status_line(time.monotonic() + 10.0)
        if done and "exit" in done:
            self.exit_code, self.cpu_s = done["exit"], done.get("cpu_s")
        with self._kill_lock:
            self._released = True
            for fd in (self.ctrl_w, self.status_r):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def kill(self):
        """Kill the student process now, from any thread (its owner then sees it crash)."""
        with self._kill_lock:       # never a write to a descriptor close() gave back
            if not self._released:
                try:
                    os.write(self.ctrl_w, b"k")
                except OSError:
                    pass


class ForkServer:
    """Start and talk to the fork server process.

    Parameters
    ----------
    preload : list of str
        Modules to import once in the server.
    python_path : list of str
        Folders prepended to the server's ``sys.path``.
    tier : str, optional
        Isolation tier of every sandbox (:mod:`grader.isolation`); None: as before tiers.
    hide : list of str or None
        Paths the container tier's chroot tree leaves out, sent once the server runs
        (while it preloads, this process builds that tree: :meth:`ready`). None: not known
        yet, the constructor returns at once and :meth:`ready` sends them; the server
        preloads meanwhile (while the grader loads the lab, on another core).
    warm : str
        Statements the server runs once after preloading (``Lab.warm``); every sandbox
        inherits what they compiled.

    Attributes
    ----------
    preload_failed : dict
        Module name -> why its import failed in the server.
    warm_failed : str or None
        ``"Type: message"`` of the exception the warm statements raised.
    needs : dict
        ``preload``, ``python_path`` (tuples), ``warm`` and ``tier``, as started.
    """

    def __init__(self, *, preload, python_path=(), tier=None, hide=(), warm=""):
        if os.geteuid() != 0:
            # the sandboxes may run as this very user: keep them out of this process's memory
            from .confine import not_dumpable
            not_dumpable()
        self.needs = {"preload": tuple(preload), "python_path": tuple(python_path), "warm": warm,
                      "tier": tier}
        # the container tier's kept tree travels in the config: the server's environment is
        # minimal. A lock the server would refuse is said here, in one line
        self._kept_tree = os.environ.get("GRADER_TREE")
        if tier == "container" and self._kept_tree:
            from .chroot_tree import open_lock
            os.close(open_lock(self._kept_tree, name="GRADER_TREE"))
        parent_sock, child_sock = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        self._lock = threading.Lock()
        self._live, self._stopped = weakref.WeakSet(), False     # see stop()
        # the server's own folder: matplotlib's configuration, and the container tier's
        # tree, which close() removes even when the server was killed while building it
        self._confdir = tempfile.mkdtemp(prefix="grader-server-")
        _seed_font_list(self._confdir)
        env = dict(SERVER_ENV, MPLCONFIGDIR=self._confdir,
                   **{k: os.environ[k] for k in PASSED_ENV if k in os.environ})
        env["PYTHONPATH"] = os.pathsep.join([_package_root()] + list(python_path)
                                            + [os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        self._module_path = env["PYTHONPATH"].split(os.pathsep)
        # the hidden paths always come later (ready()): the grader builds a batch's tree
        # meanwhile, and the server must not begin the same one
        config = json.dumps({"preload": list(preload), "python_path": list(python_path),
                             "tier": tier, "tree": self._kept_tree,
                             "scratch": self._confdir, "warm": warm})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "grader.forkserver", str(child_sock.fileno()), config],
            pass_fds=(child_sock.fileno(),), env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            # a session of its own: the terminal's Ctrl-C interrupts the grader, which stops
            # the batch (stop()), never a sandbox midway whose row would then be stored
            start_new_session=True)
        child_sock.close()
        self.sock = parent_sock
        self.preload_failed, self.warm_failed = {}, None
        self._hide_pending, self._ready = True, False
        if hide is not None:
            self.ready(hide)

    def ready(self, hide=()):
        """Wait until the server has preloaded and is ready to fork; return the server.

        Parameters
        ----------
        hide : iterable of str
            The container tier's hidden paths, when the server was started without them
            (``hide=None``); ignored once they were sent.

        Raises
        ------
        SandboxError
            When the server exits or does not start in time (it is stopped).
        """
        if self._ready:
            return self
        if self._hide_pending:
            hide = list(hide)         # read twice: by this process's tree, then by the server
            self._begin_tree(hide)
        self.sock.settimeout(START_TIMEOUT)
        try:
            if self._hide_pending:
                body = json.dumps(list(hide)).encode()
                self.sock.sendall(len(body).to_bytes(4, "big") + body)
                self._hide_pending = False
            data = b""
            while not data.endswith(b"\n"):
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise SandboxError("the fork server exited while preloading")
                data += chunk
        except socket.timeout:
            self.close()
            raise SandboxError(f"the fork server did not start within {START_TIMEOUT:.0f} s") from None
        except OSError as exc:
            self.close()
            raise SandboxError(f"the fork server exited while preloading ({exc})") from None
        ready = json.loads(data)
        self.preload_failed, self.warm_failed = ready["failed"], ready["warm_failed"]
        for name, why in self.preload_failed.items():
            log.warning("preload of %s failed in the sandbox: %s", name, why)
        self.sock.settimeout(None)
        self._ready = True
        return self

    def _begin_tree(self, hide):
        """Build the container tier's batch tree while the server preloads.

        A tree is some 30,000 links, a second of the kernel's time that the server would
        otherwise spend after its imports, before the first sandbox. The sources are the
        server's as far as they are known before it imports anything (its module path and
        the interpreter's folders); the server links what its imports add and uses this
        tree only when it was built with the same hidden paths
        (:func:`grader.chroot_tree.build_tree`). The build runs in a process of its own
        (:func:`grader.chroot_tree.main`): beside a master running in one of this process's
        threads, it took 2-3 s instead of 1. A kept tree (``GRADER_TREE``) is left to the
        server, which reuses it.

        Parameters
        ----------
        hide : list of str
            The hidden paths the server is about to be sent.
        """
        if self.needs["tier"] != "container" or self._kept_tree:
            return
        from . import chroot_tree
        job = json.dumps({"root": chroot_tree.batch_root(self._confdir), "hide": hide,
                          "sources": chroot_tree.tree_sources(self._module_path)})
        try:      # on failure the server builds the tree, or says why it cannot
            subprocess.run([sys.executable, "-I", "-S", chroot_tree.__file__], input=job, text=True,
                           capture_output=True, timeout=START_TIMEOUT, check=True)
        except subprocess.CalledProcessError as exc:
            log.info("the batch tree was left to the fork server: %s",
                     (exc.stderr.strip().splitlines() or [""])[-1])
        except (OSError, subprocess.TimeoutExpired) as exc:
            log.info("the batch tree was left to the fork server: %s", exc)

    def spawn(self, *, limits, hide, isolate=True, drop=True):
        """Fork a new sandbox; return its :class:`Sandbox` handle.

        Parameters
        ----------
        limits : grader.sandbox.Limits
        hide : list of str
            Paths to cover inside the sandbox.
        isolate : bool
            Use namespaces when root.
        drop : bool
            Drop to ``nobody`` when root.
        """
        if self._hide_pending:      # a container tree built without the hidden paths: never
            raise SandboxError("the fork server has not been told what to hide: call ready(hide)")
        self.ready()
        with self._lock:
            if self._stopped:
                raise SandboxError("the batch was stopped")
        req_r, req_w = os.pipe()
        resp_r, resp_w = os.pipe()
        ctrl_r, ctrl_w = os.pipe()
        status_r, status_w = os.pipe()
        cfg = json.dumps({"limits": limits.as_dict(), "hide": list(hide), "isolate": isolate,
                          "drop": drop}).encode()
        try:
            with self._lock:
                socket.send_fds(self.sock, [len(cfg).to_bytes(4, "big") + cfg],
                                [req_r, resp_w, ctrl_r, status_w])
        except OSError as exc:
            for fd in (req_r, req_w, resp_r, resp_w, ctrl_r, ctrl_w, status_r, status_w):
                os.close(fd)
            raise SandboxError(f"the fork server is gone: {exc}") from None
        for fd in (req_r, resp_w, ctrl_r, status_w):
            os.close(fd)
        sb = Sandbox(req_w, resp_r, ctrl_w, status_r)
        with self._lock:
            self._live.add(sb)
            stopped = self._stopped
        if stopped:                 # stop() came while it started
            sb.kill()
        return sb

    @property
    def stopped(self):
        """True once :meth:`stop` was called."""
        return self._stopped

    def stop(self):
        """Refuse new sandboxes and kill the running ones: the batch stops (its rows are dropped)."""
        with self._lock:
            self._stopped = True
            live = list(self._live)
        for sb in live:
            sb.kill()

    def shutdown(self):
        """Let the server go without waiting for it: it forks no more and removes its tree.

        The container tier's tree is some 30,000 links, which take about a second to
        remove: the batch writes its outputs meanwhile, and :meth:`close` waits.
        """
        self.sock.close()

    def close(self):
        """Stop the server and wait until it and its folder are gone."""
        try:
            self.shutdown()
        finally:
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            shutil.rmtree(self._confdir, ignore_errors=True)


def _seed_font_list(folder):
    """Copy matplotlib's font list from this user's matplotlib cache into the server's folder.

    The server's configuration folder is new for every batch, and matplotlib would spend
    a few tenths of a second of CPU rebuilding the list there when it is preloaded. The list only
    names the machine's font files; without one (a fresh machine), matplotlib builds it.

    Parameters
    ----------
    folder : str
        The fork server's ``MPLCONFIGDIR``.
    """
    cache = os.environ.get("MPLCONFIGDIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "matplotlib")
    for path in glob.glob(os.path.join(cache, "fontlist-v*.json")):
        try:
            shutil.copy(path, folder)
        except OSError:           # unreadable: matplotlib builds its own
            pass


def _tokens(buf, start):
    return sum(buf.count(c, start) for c in (b",", b"[", b"{"))


def _package_root():
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _recv_exact(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def _warm(statements):
    """Run the lab's warm statements in a namespace of their own; return why they failed, or None.

    They run before any sandbox exists, as the trusted server (a numba function compiled
    here, or loaded from numba's disk cache, is machine code every fork inherits).
    """
    if not statements:
        return None
    try:
        exec(compile(statements, "<lab warm>", "exec"), {"__name__": "__grader_warm__"})
    except Exception as exc:  # report: the grader refuses to grade with a broken warm-up
        return f"{type(exc).__name__}: {exc}"[:500]
    return None


def main(argv=None):
    """Entry point of the server process: ``python -m grader.forkserver FD CONFIG``."""
    argv = sys.argv[1:] if argv is None else argv
    sock = socket.socket(fileno=int(argv[0]))
    config = json.loads(argv[1])
    import ctypes
    ctypes.CDLL(None).prctl(1, signal.SIGKILL, 0, 0, 0)  # die with the grader
    from .confine import not_dumpable
    not_dumpable()    # nor its supervisors: no sandbox of the same user reaches their pipes
    import importlib
    failed = {}
    for name in config["preload"]:
        try:
            importlib.import_module(name)
        except Exception as exc:  # report, the grading can go on without it
            failed[name] = f"{type(exc).__name__}: {exc}"
    warm_failed = _warm(config.get("warm"))
    from . import isolation, sandbox, worker  # imported before any fork
    worker.cache_stdlib()
    if os.geteuid() == 0:
        sandbox.scan_shared_folders()
        sandbox.allow_list()      # computed once here, inherited by every sandbox
    # the grader sends the hidden paths once it has loaded the lab (see ForkServer.ready)
    head = _recv_exact(sock, 4)
    body = _recv_exact(sock, int.from_bytes(head, "big")) if head else None
    if body is None:
        return
    config["hide"] = json.loads(body)
    isolation.prepare_server(config)
    import gc
    gc.collect()
    gc.freeze()
    sock.sendall((json.dumps({"failed": failed, "warm_failed": warm_failed}) + "\n").encode())
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    while True:
        try:
            head, fds, _, _ = socket.recv_fds(sock, 4, 4)
        except OSError:
            break
        if not head:
            break
        body = _recv_exact(sock, int.from_bytes(head, "big"))
        if body is None or len(fds) != 4:
            for fd in fds:
                os.close(fd)
            break
        if os.fork() == 0:
            sock.close()
            sandbox.supervise(body.decode(), *fds)
        for fd in fds:
            os.close(fd)
    isolation.cleanup_server()


if __name__ == "__main__":
    main()
