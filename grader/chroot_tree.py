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

import errno
import hashlib
import importlib.util
import json
import os
import shutil
import site
import stat
import sys
import sysconfig

__all__ = ["tree_sources", "build_tree", "batch_root", "WORK_FOLDER"]

WORK_FOLDER = "/tmp"
"""Folder inside the tree that holds the sandboxes' working folders."""
MANIFEST = ".grader-tree.json"
FORMAT = 2
"""How a tree is built (folder modes kept since 2): a tree of another format is built anew."""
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
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        shutil.copy2(src, dst)    # another file system: copy (same mode)


def _add(src, root, hidden, counts):
    """Recreate the source ``src`` (file, link or folder) under ``root``."""
    if _under(src, hidden):
        counts["hidden"] += 1
        return
    os.makedirs(os.path.dirname(root + src), mode=0o755, exist_ok=True)
    _place(src, os.lstat(src).st_mode, root, hidden, counts)


def _place(src, mode, root, hidden, counts):
    """Recreate ``src``, of mode ``mode``, under ``root``, whose copy of its folder exists.

    One ``lstat`` per entry (the folder listing's) and one call that creates it: building
    the tree of a usual interpreter's packages and libraries (some 30,000 files) is a
    batch's fixed cost, paid before the first sandbox starts. ``hidden`` is narrowed to
    the paths inside each folder on the way down, so most folders check none.
    """
    dst = root + src
    if stat.S_ISLNK(mode):
        try:
            os.symlink(os.readlink(src), dst)
        except FileExistsError:
            pass
    elif stat.S_ISREG(mode):
        if mode & stat.S_IROTH and not mode & stat.S_IWOTH:
            try:
                _link_file(src, dst)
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
        hidden = [h for h in hidden if _under(h, (src,))]
        try:
            entries = list(os.scandir(src))
        except OSError:
            return
        for entry in entries:
            if hidden and _under(entry.path, hidden):
                counts["hidden"] += 1
                continue
            try:
                entry_mode = entry.stat(follow_symlinks=False).st_mode
            except FileNotFoundError:         # removed while the tree is built
                continue
            _place(entry.path, entry_mode, root, hidden, counts)


def build_tree(root, hidden, sources=None):
    """Build (or reuse, or complete) the tree at ``root``; return its description.

    Parameters
    ----------
    root : str
        Folder to build in (created, mode 0755). A tree already there with the same
        sources and hidden paths is reused; one with the same hidden paths whose sources
        all lie in ``sources`` gets only what it lacks (a tree built while the fork server
        preloaded, from :func:`tree_sources` given the server's path); any other is replaced.
    hidden : iterable of str
        Paths never linked (lab folder, grader package, outputs, submissions, forbidden
        sources).
    sources : list of str, optional
        What to link, as :func:`tree_sources` returns it; None: this process's sources.

    Returns
    -------
    dict
        ``root``, ``files`` (linked), ``sources``, ``hidden``; ``reused`` (the tree already
        there was kept) and ``added`` (the sources linked now).
    """
    hidden = sorted({os.path.realpath(p) for h in hidden for p in _with_bytecode(h)}
                    | {os.path.realpath(root)})
    sources = tree_sources() if sources is None else sources
    key = _key(sources, hidden)
    manifest = os.path.join(root, MANIFEST)
    try:
        with open(manifest) as fh:
            old = json.load(fh)
    except (OSError, ValueError):
        old = {}
    if old.get("key") == key:         # where it lies now: a kept tree may have been moved
        return dict(old, root=root, reused=True, added=[])
    counts = {"files": 0, "hidden": 0}
    kept = old.get("hidden") == hidden and old.get("format") == FORMAT and "sources" in old \
        and all(_under(s, sources) for s in old["sources"])
    if kept:
        # built with the same hidden paths from sources all kept: link the sources it lacks
        # (an existing entry is left as it is), so the tree is what a new build would be.
        # Its manifest goes first: a completion cut short leaves a tree the next build replaces
        os.unlink(manifest)
        counts["files"] = old.get("files", 0)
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
            "format": FORMAT}
    # root's only from its creation: another batch's sandboxes may run in a kept tree
    with open(manifest, "w", opener=lambda path, flags: os.open(path, flags, 0o600)) as fh:
        json.dump(info, fh)
    return dict(info, reused=kept, added=todo)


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
