"""The container tier's file tree (grader.chroot_tree), built from a small folder of known files."""

import errno
import glob
import json
import os
import stat
import subprocess
import sys
import time

import pytest

from grader import chroot_tree, isolation
from grader.forkserver import ForkServer
from grader_support import tree_entries


@pytest.fixture
def sources(tmp_path, monkeypatch):
    """A source folder of every kind of entry, and the tree's sources set to it and one file."""
    src = tmp_path / "src"
    (src / "pkg" / "sub").mkdir(parents=True)
    (src / "pkg" / "secret").mkdir()
    (src / "pkg" / "a.py").write_text("a = 1\n")
    (src / "pkg" / "sub" / "b.py").write_text("b = 2\n")
    (src / "pkg" / "secret" / "key.txt").write_text("hidden\n")
    (src / "pkg" / "answers.json").write_text("{}\n")
    (src / "pkg" / "open.txt").write_text("anyone may write me\n")
    os.chmod(src / "pkg" / "open.txt", 0o666)
    (src / "pkg" / "private.txt").write_text("mine\n")
    os.chmod(src / "pkg" / "private.txt", 0o600)
    os.symlink("sub/b.py", src / "pkg" / "link.py")
    os.mkfifo(src / "pkg" / "pipe")
    alone = tmp_path / "etc_file"
    alone.write_text("root:x:0:0\n")
    monkeypatch.setattr(chroot_tree, "tree_sources", lambda: [str(src / "pkg"), str(alone)])
    # made just now: trusted at once, not a second later (test_a_source_changed_just_before)
    monkeypatch.setattr(chroot_tree, "RACY_NS", 0)
    hidden = [str(src / "pkg" / "secret"), str(src / "pkg" / "answers.json")]
    return src, alone, hidden


def test_the_tree_links_readable_files_recreates_links_and_leaves_out_the_rest(tmp_path, sources):
    src, alone, hidden = sources
    root = str(tmp_path / "tree")
    info = chroot_tree.build_tree(root, hidden)
    pkg = root + str(src / "pkg")
    assert info["files"] == 3 and not info["reused"]       # a.py, b.py and the lone file
    for name in ("a.py", "sub/b.py"):
        assert os.stat(os.path.join(pkg, name)).st_ino == os.stat(src / "pkg" / name).st_ino
    assert os.stat(root + str(alone)).st_ino == os.stat(alone).st_ino
    assert os.readlink(os.path.join(pkg, "link.py")) == "sub/b.py"
    for absent in ("secret", "answers.json", "open.txt", "private.txt", "pipe"):
        assert not os.path.lexists(os.path.join(pkg, absent)), absent
    for empty in chroot_tree.EMPTY_DIRS:
        assert os.path.isdir(root + empty) and not os.listdir(root + empty)
    assert stat.S_IMODE(os.stat(root + chroot_tree.WORK_FOLDER).st_mode) == 0o711


def test_a_tree_is_reused_while_its_hidden_paths_are_the_same_and_rebuilt_otherwise(tmp_path, sources):
    src, _, hidden = sources
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, hidden)
    assert chroot_tree.build_tree(root, hidden)["reused"]
    again = chroot_tree.build_tree(root, hidden[:1])         # answers.json no longer hidden
    assert not again["reused"]
    assert os.path.exists(root + str(src / "pkg" / "answers.json"))
    assert not os.path.exists(root + str(src / "pkg" / "secret"))


def test_a_tree_of_fewer_sources_is_completed_to_what_a_new_build_holds_and_replaced_otherwise(tmp_path, sources):
    src, alone, hidden = sources
    extra = tmp_path / "extra"
    (extra / "deep").mkdir(parents=True)
    (extra / "deep" / "c.py").write_text("c = 3\n")
    (extra / "secret.txt").write_text("hidden too\n")
    hidden = hidden + [str(extra / "secret.txt")]
    first = [str(src / "pkg")]
    full = sorted([str(src / "pkg"), str(alone), str(extra)])
    fresh = chroot_tree.build_tree(str(tmp_path / "fresh"), hidden, full)
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, hidden, first)
    marker = os.path.join(root, "kept")          # gone if the tree were built anew
    open(marker, "w").close()
    done = chroot_tree.build_tree(root, hidden, full)
    assert done["reused"] and sorted(done["added"]) == sorted([str(alone), str(extra)])
    assert os.path.exists(marker)
    os.unlink(marker)
    assert tree_entries(root) == tree_entries(str(tmp_path / "fresh")) and done["files"] == fresh["files"] == 4
    assert not os.path.exists(root + str(extra / "secret.txt"))
    assert chroot_tree.build_tree(root, hidden, full)["added"] == []      # now the same key
    # another hidden path, or a source no longer wanted: built anew, without what it lacks
    again = chroot_tree.build_tree(root, hidden[1:], full)
    assert not again["reused"] and os.path.exists(root + str(src / "pkg" / "secret" / "key.txt"))
    last = chroot_tree.build_tree(root, hidden[1:], [str(alone)])
    assert not last["reused"] and not os.path.exists(root + str(src / "pkg"))


def _replace(path, text):
    """Write ``path`` anew as installers do: a new file renamed over the old (a new inode)."""
    with open(f"{path}.new", "w") as fh:
        fh.write(text)
    os.chmod(f"{path}.new", 0o644)
    os.replace(f"{path}.new", path)


@pytest.mark.parametrize("change", ["file added", "file replaced", "folder removed", "folder closed",
                                    "source file replaced"])
def test_a_kept_tree_whose_sources_changed_is_built_anew_as_a_new_build(tmp_path, sources, change):
    # a kept tree (GRADER_TREE) outlives pip installs and upgrades: serving the old files
    # beside the new ones would be neither version
    src, alone, hidden = sources
    pkg = src / "pkg"
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, hidden)
    assert chroot_tree.build_tree(root, hidden)["reused"]
    if change == "file added":
        (pkg / "sub" / "new.py").write_text("new = 1\n")
    elif change == "file replaced":
        _replace(pkg / "a.py", "a = 2\n")
    elif change == "folder removed":
        os.unlink(pkg / "sub" / "b.py")
        os.rmdir(pkg / "sub")
    elif change == "folder closed":
        os.chmod(pkg / "sub", 0o700)       # its files were readable to others through it
    else:
        _replace(alone, "root:x:0:0\nnew:x:1:1\n")
    again = chroot_tree.build_tree(root, hidden)
    fresh = str(tmp_path / "fresh")
    chroot_tree.build_tree(fresh, hidden)
    assert not again["reused"] and tree_entries(root) == tree_entries(fresh)
    for path in (pkg / "a.py", alone):
        assert os.stat(root + str(path)).st_ino == os.stat(path).st_ino
    if change == "folder closed":
        assert stat.S_IMODE(os.stat(root + str(pkg / "sub")).st_mode) == 0o700
    assert chroot_tree.build_tree(root, hidden)["reused"]       # and kept from then on


def test_a_kept_tree_follows_a_file_changed_in_place_and_a_copy_is_stamped_itself(tmp_path, sources, monkeypatch):
    src, alone, hidden = sources
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, hidden)
    with open(src / "pkg" / "a.py", "a") as fh:        # the same inode: the tree's file too
        fh.write("b = 1\n")
    assert chroot_tree.build_tree(root, hidden)["reused"]
    assert open(root + str(src / "pkg" / "a.py")).read() == "a = 1\nb = 1\n"
    # another file system: files are copied, and a copy does not follow its source
    def cross_device(*args, **kwargs):
        raise OSError(errno.EXDEV, "Invalid cross-device link")
    monkeypatch.setattr(chroot_tree.os, "link", cross_device)
    copied = str(tmp_path / "copied")
    chroot_tree.build_tree(copied, hidden)
    assert chroot_tree.build_tree(copied, hidden)["reused"]
    with open(src / "pkg" / "sub" / "b.py", "a") as fh:
        fh.write("c = 3\n")
    assert not chroot_tree.build_tree(copied, hidden)["reused"]
    assert open(copied + str(src / "pkg" / "sub" / "b.py")).read() == "b = 2\nc = 3\n"


def test_a_source_changed_just_before_the_tree_is_built_is_checked_again_next_time(tmp_path, sources, monkeypatch):
    # file times advance by the clock's tick: a folder changed in the tick its stamp was
    # taken in may change again without a new time, so such a stamp never matches
    src, _, hidden = sources
    monkeypatch.setattr(chroot_tree, "RACY_NS", 10 ** 9)
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, hidden)                 # its sources were made just now
    assert not chroot_tree.settled(root) and not chroot_tree.build_tree(root, hidden)["reused"]
    now = time.time_ns()
    monkeypatch.setattr(chroot_tree.time, "time_ns", lambda: now + 2 * 10 ** 9)   # two seconds on
    chroot_tree.build_tree(root, hidden)
    assert chroot_tree.settled(root) and chroot_tree.build_tree(root, hidden)["reused"]
    assert not chroot_tree.settled(str(tmp_path / "none"))


def test_a_kept_tree_in_use_is_never_rebuilt_under_its_batch(tmp_path, sources):
    # two batches at once from one GRADER_TREE: a lab hiding other paths, or a package
    # changed meanwhile, gets a tree of its own; the one in use stays as it is
    src, _, hidden = sources
    root, spare = str(tmp_path / "kept"), str(tmp_path / "spare")
    first = chroot_tree.kept_tree(root, hidden, spare)
    assert not first["spare"] and first["root"] == root
    marker = os.path.join(root, "kept")
    open(marker, "w").close()
    try:
        same = chroot_tree.kept_tree(root, hidden, spare)          # the same lab: shared
        assert not same["spare"] and same["reused"] and same["root"] == root
        os.close(same["lock"])
        other = chroot_tree.kept_tree(root, hidden[:1], spare)     # answers.json shown
        assert other["spare"] and other["root"] == spare
        assert os.path.exists(spare + str(src / "pkg" / "answers.json"))
        os.close(other["lock"])
        (src / "pkg" / "sub" / "new.py").write_text("new = 1\n")
        changed = chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare2"))
        assert changed["spare"] and os.path.exists(changed["root"] + str(src / "pkg" / "sub" / "new.py"))
        os.close(changed["lock"])
        assert os.path.exists(marker) and not os.path.exists(root + str(src / "pkg" / "sub" / "new.py"))
    finally:
        os.close(first["lock"])
    # no batch left in it: the next one rebuilds the kept tree itself
    alone = chroot_tree.kept_tree(root, hidden[:1], str(tmp_path / "spare3"))
    os.close(alone["lock"])
    assert not alone["spare"] and not os.path.exists(marker)
    assert os.path.exists(root + str(src / "pkg" / "answers.json"))
    assert stat.S_IMODE(os.stat(root + ".lock").st_mode) == 0o600


def test_a_tree_built_by_the_file_run_on_its_own_is_the_one_built_here(tmp_path, sources):
    # the grader builds a batch's tree in a process of its own (python -I chroot_tree.py)
    src, alone, hidden = sources
    wanted = [str(src / "pkg"), str(alone)]
    here = chroot_tree.build_tree(str(tmp_path / "here"), hidden, wanted)
    job = json.dumps({"root": str(tmp_path / "there"), "hide": hidden, "sources": wanted})
    run = subprocess.run([sys.executable, "-I", "-S", chroot_tree.__file__], input=job, text=True,
                         capture_output=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert tree_entries(str(tmp_path / "there")) == tree_entries(str(tmp_path / "here")) and here["files"] == 3
    with open(tmp_path / "there" / chroot_tree.MANIFEST) as fh:
        there = json.load(fh)
    assert there["sources"] == wanted and there["files"] == 3
    assert not os.path.exists(tmp_path / "there" / str(src / "pkg" / "secret").lstrip("/"))


@pytest.mark.skipif("container" not in isolation.available_tiers(), reason="the container tier needs root")
def test_the_grader_begins_the_batch_tree_and_the_server_keeps_and_completes_it(monkeypatch, tmp_path):
    # the server links what its imports add to the grader's part: the tree is a new build's
    monkeypatch.delenv("GRADER_TREE", raising=False)
    import _pytest
    import numpy
    hidden = [os.path.dirname(_pytest.__file__)]
    server = ForkServer(preload=["json", "numpy"], tier="container", hide=None)
    begin = server._begin_tree
    root = chroot_tree.batch_root(server._confdir)

    def begin_and_mark(hide):
        begin(hide)
        open(os.path.join(root, "kept"), "w").close()    # a new build would remove it

    monkeypatch.setattr(server, "_begin_tree", begin_and_mark)
    try:
        server.ready(hidden)
        with open(os.path.join(root, chroot_tree.MANIFEST)) as fh:
            sources = json.load(fh)["sources"]
        assert os.path.exists(os.path.join(root, "kept"))
        os.unlink(os.path.join(root, "kept"))
        begun = chroot_tree.tree_sources(server._module_path)
        assert all(chroot_tree._under(s, sources) for s in begun)
        assert chroot_tree._under(os.path.dirname(numpy.__file__), sources)
        fresh = chroot_tree.build_tree(str(tmp_path / "fresh"), hidden, sources)
        assert tree_entries(root) == tree_entries(str(tmp_path / "fresh"))
        assert fresh["files"] > 1000
        assert not os.path.lexists(root + hidden[0])
    finally:
        server.close()


@pytest.mark.skipif("container" not in isolation.available_tiers(), reason="the container tier needs root")
# a stop without a kill is also what the shutdown test below sees: that case runs with the slow checks
@pytest.mark.parametrize("killed", [pytest.param(False, marks=pytest.mark.slow), True])
def test_a_batch_tree_is_removed_when_its_server_stops_or_is_killed(monkeypatch, killed):
    # a server killed while it builds or serves (a Ctrl-C, a test stopping it early) cannot
    # remove its tree itself: the tree lies in the server's folder, which close() removes
    monkeypatch.delenv("GRADER_TREE", raising=False)
    server = ForkServer(preload=["json"], tier="container", hide=[])
    try:
        trees = glob.glob(os.path.join(server._confdir, "grader-tree", "root"))
        assert len(trees) == 1 and os.path.isdir(trees[0] + chroot_tree.WORK_FOLDER)
        if killed:
            server.proc.kill()
            server.proc.wait()
    finally:
        server.close()
    assert not os.path.exists(trees[0]) and not os.path.exists(server._confdir)


@pytest.mark.skipif("container" not in isolation.available_tiers(), reason="the container tier needs root")
def test_after_shutdown_the_server_removes_its_tree_itself_and_forks_no_more(monkeypatch):
    # what a batch relies on to write its outputs while the tree goes
    from grader.errors import SandboxError
    from grader.sandbox import Limits
    monkeypatch.delenv("GRADER_TREE", raising=False)
    server = ForkServer(preload=["json"], tier="container", hide=[])
    try:
        trees = glob.glob(os.path.join(server._confdir, "grader-tree", "root"))
        assert len(trees) == 1
        server.shutdown()
        assert server.proc.wait(timeout=60) == 0
        assert not os.path.exists(trees[0]) and os.path.isdir(server._confdir)   # not close()'s work
        with pytest.raises(SandboxError):
            server.spawn(limits=Limits(), hide=[])
    finally:
        server.close()
    assert not os.path.exists(server._confdir)


def test_a_kept_tree_replaced_between_its_build_and_its_shared_lock_is_not_used(tmp_path, sources, monkeypatch):
    # the exclusive lock goes before the shared one is held: another batch may replace the
    # tree in between. Its manifest may then have the same inode (the one just freed) and,
    # on a clock of coarse ticks, the same modification time: that batch's tree must not
    # be taken for this one's, which hides answers.json (a file system that gives the new
    # manifest another inode shows nothing here)
    src, _, hidden = sources
    root = str(tmp_path / "kept")
    manifest = os.path.join(root, chroot_tree.MANIFEST)
    flock = chroot_tree.fcntl.flock

    def other_batch_in_between(fd, op):
        if op == chroot_tree.fcntl.LOCK_SH:
            before = os.stat(manifest)
            chroot_tree.build_tree(root, hidden[:1])           # another lab: answers.json shown
            os.utime(manifest, ns=(before.st_atime_ns, before.st_mtime_ns))    # a coarse tick
        flock(fd, op)

    monkeypatch.setattr(chroot_tree.fcntl, "flock", other_batch_in_between)
    got = chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare"))
    os.close(got["lock"])
    assert not os.path.exists(got["root"] + str(src / "pkg" / "answers.json"))


@pytest.mark.parametrize("lock", ["a symbolic link", "another user's", "readable by others"])
def test_a_lock_another_user_could_hold_is_refused(tmp_path, sources, lock):
    # anyone who can open DIR.lock can flock it (read access is enough): holding it
    # exclusively stops every batch, shared makes each build a tree of its own
    _, _, hidden = sources
    root = str(tmp_path / "kept")
    path = root + ".lock"
    if lock == "a symbolic link":
        os.symlink(str(tmp_path / "elsewhere"), path)
    else:
        with open(path, "w"):
            pass
        os.chmod(path, 0o600 if lock == "another user's" else 0o644)
        if lock == "another user's":
            if os.geteuid() != 0:
                pytest.skip("giving a file to another user needs root")
            os.chown(path, 12345, 12345)
    with pytest.raises(ValueError, match="root"):
        chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare"))
    assert not os.path.exists(root) and not os.path.exists(tmp_path / "elsewhere")


def test_a_refused_lock_stops_the_batch_with_one_line_before_any_server(tmp_path, monkeypatch):
    # the fork server would refuse it after its imports, with a traceback and no reason told
    path = tmp_path / "kept.lock"
    path.write_text("")
    os.chmod(path, 0o644)
    monkeypatch.setenv("GRADER_TREE", str(tmp_path / "kept"))
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("a server was started"))
    with pytest.raises(ValueError, match=r"^GRADER_TREE: its lock .*kept\.lock is not a file only this user"):
        ForkServer(preload=["json"], tier="container", hide=[])


def test_a_kept_tree_holds_no_working_folder_a_batch_left(tmp_path, sources):
    # a supervisor killed before it removes its sandbox's folder (the grader stopped, the
    # machine out of memory) leaves a student's files: a batch tree goes with its batch, a
    # kept one must not hand them to the next
    _, _, hidden = sources
    root = str(tmp_path / "kept")
    os.close(chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare"))["lock"])
    left = root + chroot_tree.WORK_FOLDER + "/w4242"
    os.makedirs(left + "/deep")
    with open(left + "/deep/answers.txt", "w") as fh:
        fh.write("a student's work\n")
    for path in (left, left + "/deep", left + "/deep/answers.txt"):
        os.chown(path, isolation.UID_BASE + 4242, isolation.UID_BASE + 4242)   # as its sandbox's
    again = chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare"))
    os.close(again["lock"])
    fresh = str(tmp_path / "fresh")
    chroot_tree.build_tree(fresh, hidden)
    assert again["reused"] and not again["spare"]
    assert tree_entries(root) == tree_entries(fresh)


def test_a_kept_tree_in_a_folder_not_made_yet_is_built_there(tmp_path, sources):
    # the guide's GRADER_TREE=/var/cache/ecool-grader/tree: no folder of the machine yet,
    # and the lock beside the tree is opened before the tree is built
    _, _, hidden = sources
    root = str(tmp_path / "cache" / "ecool-grader" / "tree")
    got = chroot_tree.kept_tree(root, hidden, str(tmp_path / "spare"))
    os.close(got["lock"])
    assert got["root"] == root and not got["spare"] and os.path.isdir(root + chroot_tree.WORK_FOLDER)
