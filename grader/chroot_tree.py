"""A file tree to ``chroot`` into, built without mounts (root without CAP_SYS_ADMIN).

Docker's default seccomp profile (Gradescope's containers) refuses ``mount`` and
``unshare``, so the allow-listed root of the full sandbox (read-only bind mounts) cannot
be built there; ``chroot`` is still allowed. This module builds the same idea from hard
links: each folder of :func:`tree_sources` is recreated under a new root (one that others
may not enter or list stays so), every regular file in it is linked (the same inode: no
copy, same owner and mode), a symbolic link is recreated as it is, and nothing under a
hidden path is entered. The student, once chrooted and without privilege, can read what
it could read before in those folders and nothing else; it cannot write any of it (root
owns the folders, no file is its own or writable by others).

The pure-Python standard library is not linked: the sandbox serves it from memory
(:func:`grader.worker.cache_stdlib`); its compiled modules (``lib-dynload``) are.
"""

import array
import errno
import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import site
import stat
import sys
import sysconfig
import time

__all__ = ["tree_sources", "build_tree", "kept_tree", "open_lock", "batch_root", "WORK_FOLDER"]

WORK_FOLDER = "/tmp"
"""Folder inside the tree that holds the sandboxes' working folders."""
MANIFEST = ".grader-tree.json"
FORMAT = 4
"""How a tree is built (folder modes kept since 2, sources stamped since 3, digested since 4):
a tree of another format is built anew."""
RACY_NS = 1_000_000_000
"""A source changed this recently when it is stamped may change again unseen (file times
advance by the clock's tick): its stamp never matches, and the tree is built anew next time."""
EMPTY_DIRS = ("/proc", "/dev", "/home")
LIBRARY_DIRS = ("/lib64", "/lib", "/usr/lib", "/usr/lib64", "/usr/local/lib")
ETC_FILES = ("/etc/passwd", "/etc/group", "/etc/nsswitch.conf", "/etc/localtime", "/etc/ld.so.cache",
             "/etc/ld.so.conf", "/etc/mime.types")


def _under(path, roots):
    return any(path == r or path.startswith(r.rstrip("/") + "/") for r in roots)


def tree_sources(path=None):
    """Folders and files the tree holds: packages, compiled modules, shared libraries.

    Parameters
    ----------
    path : list of str, optional
        Module folders of the process the tree is for (its ``PYTHONPATH``), when that
        process is not this one: the sources are then those folders and the interpreter's
        own, all known before it imports anything. None: this process's ``sys.path`` and
        the folders of the top-level modules it imported (an editable install's finder
        imports from elsewhere), which may add to the former.

    Returns
    -------
    list of str
        Real paths, none inside another, the interpreter's pure-Python standard library
        excluded.
    """
    paths = sysconfig.get_paths()
    stdlib = os.path.realpath(paths["stdlib"])
    # the compiled standard modules lie in the base interpreter's folder, not a venv's
    base = sysconfig.get_path("platstdlib", vars={"platbase": sys.base_exec_prefix,
                                                  "installed_platbase": sys.base_exec_prefix})
    wanted = {paths["purelib"], paths["platlib"], os.path.join(base, "lib-dynload")}
    wanted |= set(site.getsitepackages())
    # the process's working folder (``python -m``'s first path) is never a source, nor the
    # folder of a module imported from it: it may be the course folder the submissions lie in
    here = os.path.realpath(os.getcwd())
    wanted |= {p for p in (sys.path if path is None else path)
               if p and os.path.isdir(p) and os.path.realpath(p) != here}
    for name, module in list(sys.modules.items()) if path is None else ():
        f = getattr(module, "__file__", None)
        folder = os.path.dirname(os.path.abspath(f)) if "." not in name and f else None
        if folder and os.path.realpath(folder) != here:
            wanted.add(folder)
    multiarch = sysconfig.get_config_var("MULTIARCH") or ""
    wanted |= {os.path.join(d, multiarch) if multiarch else d for d in LIBRARY_DIRS}
    wanted |= set(ETC_FILES)
    real = set()
    for p in wanted:
        if not p or not os.path.exists(p):
            continue
        r = os.path.realpath(p)
        if stdlib.startswith(r + "/") or r == stdlib or (r.startswith(stdlib + "/")
                                                          and not r.endswith("lib-dynload")):
            continue          # served from memory; its site-packages is listed separately
        if r in ("/lib", "/usr/lib", "/usr/lib64", "/usr/local/lib") and multiarch:
            continue          # only the multiarch library folder, not every package's data
        real.add(r)
    return sorted(p for p in real if not any(p != q and p.startswith(q.rstrip("/") + "/") for q in real))


def batch_root(scratch):
    """Where a batch's tree is built in the fork server's folder ``scratch`` (one per server).

    The grader builds it there while the server preloads, and the server completes it
    (:func:`build_tree`); the server removes the folder holding it when it stops.
    """
    return os.path.join(scratch, "grader-tree", "root")


def _with_bytecode(path):
    """``path`` and, for a Python source, the bytecode files Python may write for it.

    A lab hides a forbidden module's bytecode when it exists as the lab is loaded; the fork
    server's imports (without the grader's ``PYTHONDONTWRITEBYTECODE``) may write it while
    the tree is built. Both the given path's folder and its real path's are where an
    import writes them.

    Parameters
    ----------
    path : str
        A hidden path, as given.

    Returns
    -------
    set of str
        ``path``, and its legacy and ``__pycache__`` bytecode files when it ends in ``.py``.
    """
    out = {path}
    for source in {path, os.path.realpath(path)}:
        if source.endswith(".py"):
            out.add(source + "c")
            out.update(importlib.util.cache_from_source(source, optimization=level)
                       for level in ("", 1, 2))
    return out


def _key(sources, hidden):
    # only these change the tree: those inside a source, and those holding one (left out whole)
    inside = sorted(h for h in hidden if _under(h, sources) or any(_under(s, (h,)) for s in sources))
    blob = json.dumps({"sources": sources, "hidden": inside, "python": sys.version,
                       "format": FORMAT}).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _link_file(src, dst):
    """Link ``src`` at ``dst``; return True when it had to be copied (another file system)."""
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        shutil.copy2(src, dst)    # same mode
        return True
    return False


def _stamp(path, st, linked=False):
    """What must be unchanged for the tree's copy of ``path`` (of status ``st``) to be current.

    A folder's inode, modification and change times move when an entry is added, removed,
    renamed or replaced in it, or its mode changes. A linked file shares its inode with the
    source, so a change made in place is the tree's too, and only its inode is stamped (each
    link changes its change time): a source file that is not in a folder of sources
    (``/etc/passwd``) is replaced by renaming a new inode there. A copy does not follow its
    source: its times are stamped too.
    """
    if linked:
        return [path, st.st_ino, None, None]
    racy = max(st.st_mtime_ns, st.st_ctime_ns) >= time.time_ns() - RACY_NS
    return [path, -1 if racy else st.st_ino, st.st_mtime_ns, st.st_ctime_ns]


def _unchanged(stamps):
    """True when every stamped source still has its stamp (:func:`_stamp`)."""
    for path, ino, mtime, ctime in stamps:
        try:
            st = os.lstat(path)
        except OSError:
            return False
        if st.st_ino != ino or mtime is not None and (st.st_mtime_ns, st.st_ctime_ns) != (mtime, ctime):
            return False
    return True


def _add(src, root, hidden, counts):
    """Recreate the source ``src`` (file, link or folder) under ``root``."""
    if _under(src, hidden):
        counts["hidden"] += 1
        return
    os.makedirs(os.path.dirname(root + src), mode=0o755, exist_ok=True)
    st = os.lstat(src)
    if not stat.S_ISDIR(st.st_mode):
        counts["stamps"].append(_stamp(src, st, linked=True))    # a copy's own stamp follows
    counts["digests"][src] = _digest(src, st, hidden, counts, lambda path, entry_st: _place(
        path, entry_st, root, counts))


def _digest(src, st, hidden, counts, place=None):
    """Digest of the inode and mode of ``src`` (``st``) and of all a tree takes under it.

    What a build decides from (a file's mode: readable by others, not writable by them; a
    folder's) without a folder time moving: a file's mode changed in place (``chmod``) is
    the tree's link's too, and a new build would link it or leave it out otherwise. Which
    entries there are, and their names, are the folders' stamps' (:func:`_stamp`). Each
    entry is given to ``place`` as it is met, a folder before what it holds: the build
    digests what it recreates, a check (no ``place``) walks the same way, in the order the
    folders list their entries (another order, were it to happen, only rebuilds the tree).

    Parameters
    ----------
    src : str
        A source, not hidden.
    st : os.stat_result
        Its ``lstat``.
    hidden : list of str
        Hidden paths; ``hidden`` is narrowed to the paths inside each folder on the way
        down, so most folders check none.
    counts : dict
        Its ``hidden`` counts the entries left out.
    place : callable, optional
        Called with each entry's path and status.

    Returns
    -------
    str
        Hexadecimal SHA-256.
    """
    # two numbers an entry, hashed once: a walk of some 35,000 entries is mostly their lstat
    values = [st.st_ino, st.st_mode]
    if place:
        place(src, st)
    folders = [(src, hidden)] if stat.S_ISDIR(st.st_mode) else []
    while folders:
        path, hidden = folders.pop()
        hidden = [h for h in hidden if _under(h, (path,))]
        try:
            with os.scandir(path) as listing:
                entries = list(listing)
        except OSError:
            continue
        for entry in entries:
            if hidden and _under(entry.path, hidden):
                counts["hidden"] += 1
                continue
            try:
                entry_st = entry.stat(follow_symlinks=False)
            except FileNotFoundError:         # removed while the tree is built
                continue
            values += (entry_st.st_ino, entry_st.st_mode)
            if place:
                place(entry.path, entry_st)   # a folder's stamp before its listing: a later change shows
            if stat.S_ISDIR(entry_st.st_mode):
                folders.append((entry.path, hidden))
    return hashlib.sha256(array.array("Q", values).tobytes()).hexdigest()


def _place(src, st, root, counts):
    """Recreate ``src``, of status ``st``, under ``root``, whose copy of its folder exists.

    One ``lstat`` per entry (the folder listing's) and one call that creates it: building
    the tree of a usual interpreter's packages and libraries (some 30,000 files) is a
    batch's fixed cost, paid before the first sandbox starts.
    """
    dst = root + src
    mode = st.st_mode
    if stat.S_ISLNK(mode):
        try:
            os.symlink(os.readlink(src), dst)
        except FileExistsError:
            pass
    elif stat.S_ISREG(mode):
        if mode & stat.S_IROTH and not mode & stat.S_IWOTH:
            try:
                if _link_file(src, dst):
                    counts["stamps"].append(_stamp(src, st))
            except FileExistsError:
                return
            counts["files"] += 1
    elif stat.S_ISDIR(mode):      # devices, sockets, pipes: never in the tree
        try:
            os.mkdir(dst, 0o755)
            # a folder others may not enter or list stays so: its readable files were not
            # theirs to read (the folders above a source are opened: the interpreter's may
            # lie in root's home)
            if (mode & 0o005) != 0o005:
                os.chmod(dst, (stat.S_IMODE(mode) | 0o700) & 0o755)
        except FileExistsError:
            pass
        counts["stamps"].append(_stamp(src, st))


def _manifest(root):
    """The manifest of the tree at ``root``, or an empty dict when there is none to trust.

    Only this user may have written the tree's folder and its manifest: a folder another
    user made beforehand, or one others may write, holds what they put there.
    """
    path = os.path.join(root, MANIFEST)
    for written in (root, path):
        try:
            st = os.lstat(written)
        except OSError:
            return {}
        if st.st_uid != os.geteuid() or st.st_mode & 0o022 or stat.S_ISLNK(st.st_mode):
            return {}
    try:
        with open(path) as fh:
            old = json.load(fh)
    except (OSError, ValueError):
        return {}
    return old if isinstance(old, dict) else {}


def _current(old, walk):
    """True when the tree of manifest ``old`` is still what its build made of its sources.

    Its stamps (:func:`_stamp`, one at least of each source) and, when ``walk``, each
    source's digest (:func:`_digest`) are unchanged; a manifest lacking them, or malformed,
    describes no tree to keep.
    """
    try:
        stamped = {stamp[0] for stamp in old["stamps"]}
        if old["format"] != FORMAT or not _unchanged(old["stamps"]):
            return False
        for src in old["sources"]:
            if _under(src, old["hidden"]):
                continue
            if src not in stamped:
                return False
            if walk and _digest(src, os.lstat(src), old["hidden"], {"hidden": 0}) != old["digests"][src]:
                return False
    except (OSError, KeyError, TypeError, ValueError, AttributeError):
        return False
    return True


def build_tree(root, hidden, sources=None, build=True, fresh=False):
    """Build (or reuse, or complete) the tree at ``root``; return its description.

    Parameters
    ----------
    root : str
        Folder to build in (created, mode 0755). A tree already there with the same
        sources and hidden paths is reused while its sources are unchanged (no folder of
        them, no source file, no copied file has another inode, modification or change time
        than when it was linked, no entry another mode or inode); one with the same hidden
        paths whose unchanged sources all lie in ``sources`` gets only what it lacks (a
        tree built while the fork server preloaded, from :func:`tree_sources` given the
        server's path); any other is replaced.
    hidden : iterable of str
        Paths never linked (lab folder, grader package, outputs, submissions, forbidden
        sources).
    sources : list of str, optional
        What to link, as :func:`tree_sources` returns it; None: this process's sources.
    build : bool
        False: only reuse the tree there as it is, else return None.
    fresh : bool
        True: a tree there was begun for the same batch, moments ago (the batch tree the
        grader begins): its sources' files are not walked again to see their modes
        unchanged, only its stamps are checked.

    Returns
    -------
    dict or None
        ``root``, ``files`` (linked), ``sources``, ``hidden``; ``reused`` (the tree already
        there was kept) and ``added`` (the sources linked now).
    """
    hidden = sorted({os.path.realpath(p) for h in hidden for p in _with_bytecode(h)}
                    | {os.path.realpath(root)})
    sources = tree_sources() if sources is None else sources
    key = _key(sources, hidden)
    manifest = os.path.join(root, MANIFEST)
    old = _manifest(root)
    # a tree whose sources changed since (a package installed, upgraded or removed) would
    # serve the old files beside the new: it is built anew
    # (walking the sources costs a fraction of a build: only for a tree that could be kept)
    current = (old.get("key") == key or old.get("hidden") == hidden) and _current(old, not fresh)
    if old.get("key") == key and current:     # where it lies now: a kept tree may have been moved
        return dict(old, root=root, reused=True, added=[])
    if not build:
        return None
    counts = {"files": 0, "hidden": 0, "stamps": [], "digests": {}}
    kept = current and old["hidden"] == hidden and all(_under(s, sources) for s in old["sources"])
    if kept:
        # built with the same hidden paths from sources all kept: link the sources it lacks
        # (an existing entry is left as it is), so the tree is what a new build would be.
        # Its manifest goes first: a completion cut short leaves a tree the next build replaces
        os.unlink(manifest)
        counts.update(files=old["files"], stamps=old["stamps"], digests=old["digests"])
        todo = [s for s in sources if not _under(s, old["sources"])]
    else:
        if os.path.isdir(root):
            shutil.rmtree(root)
        os.makedirs(root, mode=0o755)
        os.chmod(root, 0o755)
        todo = sources
    for src in todo:
        _add(src, root, hidden, counts)
    for empty in EMPTY_DIRS:      # present, as on any system, and empty: no /proc is mounted
        os.makedirs(root + empty, mode=0o555, exist_ok=True)
    work = root + WORK_FOLDER
    os.makedirs(work, mode=0o711, exist_ok=True)
    os.chmod(work, 0o711)     # sandboxes may enter their own folder, never list the others
    info = {"key": key, "root": root, "files": counts["files"], "sources": sources, "hidden": hidden,
            "format": FORMAT, "stamps": counts["stamps"], "digests": counts["digests"],
            "build": os.urandom(16).hex()}
    # root's only from its creation: another batch's sandboxes may run in a kept tree
    with open(manifest, "w", opener=lambda path, flags: os.open(path, flags, 0o600)) as fh:
        json.dump(info, fh)
    return dict(info, reused=kept, added=todo)


def settled(root):
    """True when the tree at ``root`` will be reused while its sources stay as they are.

    False when one of them had changed just before it was stamped (:data:`RACY_NS`), or
    there is no tree to trust (:func:`_manifest`).
    """
    stamps = _manifest(root).get("stamps")
    return bool(stamps) and all(ino != -1 for _, ino, _, _ in stamps)


def open_lock(root, name="root"):
    """Open (made if need be) the lock of the kept tree at ``root``; return its descriptor.

    Parameters
    ----------
    root : str
        The kept tree's folder; its lock is ``root + ".lock"`` (its folder is made).
    name : str
        What to call ``root`` in an error (the parameter, or ``GRADER_TREE``).

    Raises
    ------
    ValueError
        When the lock is a symbolic link, or a file another user owns or may open.
    """
    flags = os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW
    path = root.rstrip("/") + ".lock"
    os.makedirs(os.path.dirname(path), mode=0o755, exist_ok=True)    # as build_tree makes root's
    try:
        lock = os.open(path, flags, 0o600)
    except OSError as exc:
        if exc.errno != errno.ELOOP:
            raise
        raise ValueError(f"{name}: its lock {path} is a symbolic link") from None
    st = os.fstat(lock)
    # whoever may open the lock may flock it: exclusively, no batch would run; shared,
    # every one would build a tree of its own
    if st.st_uid != os.geteuid() or st.st_mode & 0o077 or not stat.S_ISREG(st.st_mode):
        os.close(lock)
        raise ValueError(f"{name}: its lock {path} is not a file only this user may open")
    return lock


def kept_tree(root, hidden, spare):
    """Use the tree kept at ``root`` (``GRADER_TREE``) for one batch; return its description.

    Batches may run at once from one kept tree, and none may see it rebuilt under its
    sandboxes: each holds a shared lock on ``root + ".lock"`` while it runs, and the tree
    is built, completed or replaced only under an exclusive one. A batch that needs
    another tree than the one in use (another lab's hidden paths, a package changed
    meanwhile) builds a tree of its own at ``spare``.

    Parameters
    ----------
    root : str
        The kept tree's folder.
    hidden : iterable of str
        As :func:`build_tree`'s.
    spare : str
        Where to build this batch's own tree when the kept one is in use and not the one
        it needs (its caller removes it).

    Returns
    -------
    dict
        :func:`build_tree`'s description, with ``lock`` (the descriptor holding the shared
        lock: keep it open while the batch runs) and ``spare`` (True: built at ``spare``).

    Raises
    ------
    ValueError
        From :func:`open_lock`.
    """
    hidden = list(hidden)
    lock = open_lock(root)
    info = None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fcntl.flock(lock, fcntl.LOCK_SH)     # waits while another batch builds it
    else:
        info = build_tree(root, hidden)
        # no batch runs in it: a sandbox's working folder (its student's, where the build
        # made all else this user's: sources may lie in /tmp) still there was left by a
        # supervisor killed before it removed it, with that student's files
        with os.scandir(root + WORK_FOLDER) as entries:
            for left in entries:
                if left.stat(follow_symlinks=False).st_uid != os.geteuid():
                    shutil.rmtree(left.path)
        built = info.get("build")
        # not atomic: the exclusive lock goes before the shared one is held, and another
        # batch may have replaced the tree in between (its manifest may have the inode just
        # freed, and the same time on a clock of coarse ticks: the build's random name tells)
        fcntl.flock(lock, fcntl.LOCK_SH)
        if _manifest(root).get("build") != built:
            info = None
    info = info or build_tree(root, hidden, build=False)
    if info is None:
        return dict(build_tree(spare, hidden), lock=lock, spare=True)
    return dict(info, lock=lock, spare=False)


def main():
    """Build a tree in a process of its own: ``python chroot_tree.py`` with a JSON job on stdin.

    The job is ``{"root", "hide", "sources"}``, the arguments of :func:`build_tree`. The
    grader builds a batch's tree beside the fork server's imports and its own work (a
    master running in a thread): in one of its threads, the build's Python loop would wait
    for the interpreter lock that thread holds. The file runs by its path (``python -I``):
    it imports the standard library only, not the grader's package.
    """
    job = json.load(sys.stdin)
    build_tree(job["root"], job["hide"], job["sources"])


if __name__ == "__main__":
    main()
