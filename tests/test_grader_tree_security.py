"""The container tier's tree holds nothing a new build would leave out (grader.chroot_tree).

A tree is reused (same key) or completed (same hidden paths, fewer sources) instead of being
built anew: each test makes a tree that way and compares it with a new build in another
folder, which is the tree's definition.
"""

import errno
import importlib.util
import json
import os
import stat
import sys

import pytest

from grader import chroot_tree, isolation
from grader.forkserver import ForkServer
from grader_support import tree_entries


@pytest.fixture
def folders(tmp_path, monkeypatch):
    """Two source folders: ``pkg`` (a module, a private folder) and ``extra`` (two modules)."""
    monkeypatch.setattr(chroot_tree, "RACY_NS", 0)      # made just now, trusted at once
    pkg, extra = tmp_path / "src" / "pkg", tmp_path / "extra"
    (pkg / "private").mkdir(parents=True)
    (pkg / "a.py").write_text("a = 1\n")
    # a readable file in a folder only its owner may enter: no one else could read it
    (pkg / "private" / "token.txt").write_text("secret\n")
    os.chmod(pkg / "private", 0o700)
    extra.mkdir()
    for name in ("c.py", "d.py"):
        (extra / name).write_text(f"{name[0]} = 3\n")
    return pkg, extra


def _disk_full_at(monkeypatch, name):
    """Make linking the file ``name`` fail as on a full disk (every other file links)."""
    link = chroot_tree._link_file

    def full(src, dst):
        if os.path.basename(src) == name:
            raise OSError(errno.ENOSPC, "No space left on device")
        link(src, dst)

    monkeypatch.setattr(chroot_tree, "_link_file", full)


def test_a_completion_cut_short_is_not_reused_as_the_tree_it_began_from(tmp_path, folders, monkeypatch):
    # a kept tree (GRADER_TREE) being completed when the disk fills or the grader is killed:
    # the next batch with the first sources must not find the part it linked of the others
    pkg, extra = folders
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, [], [str(pkg)])
    later = tmp_path / "later"           # linked after extra: extra is whole when it fails
    later.mkdir()
    (later / "z.py").write_text("z = 0\n")
    _disk_full_at(monkeypatch, "z.py")
    with pytest.raises(OSError):
        chroot_tree.build_tree(root, [], sorted([str(pkg), str(extra), str(later)]))
    monkeypatch.undo()
    chroot_tree.build_tree(root, [], [str(pkg)])
    chroot_tree.build_tree(str(tmp_path / "fresh"), [], [str(pkg)])
    assert tree_entries(root) == tree_entries(str(tmp_path / "fresh"))
    assert not os.path.lexists(root + str(extra / "c.py"))


def test_a_tree_is_not_reused_once_a_folder_holding_a_source_is_hidden(tmp_path, folders):
    # the key counted only hidden paths inside the sources: hiding the folder a source lies
    # in (a lab folder holding its python_path) left the tree, and the source, as they were
    pkg, _ = folders
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, [], [str(pkg)])
    info = chroot_tree.build_tree(root, [str(pkg.parent)], [str(pkg)])
    assert not info["reused"]
    assert not os.path.lexists(root + str(pkg / "a.py"))


def test_a_folder_others_cannot_enter_is_not_opened_to_them_in_the_tree(tmp_path, folders, monkeypatch):
    # the student could not read token.txt before (its folder is 0700): nor in the tree
    pkg, _ = folders
    root = str(tmp_path / "tree")
    # a tree kept from a version that opened every folder is built anew, not reused
    monkeypatch.setattr(chroot_tree, "FORMAT", chroot_tree.FORMAT - 1)
    chroot_tree.build_tree(root, [], [str(pkg)])
    monkeypatch.undo()
    assert not chroot_tree.build_tree(root, [], [str(pkg)])["reused"]
    mode = stat.S_IMODE(os.stat(root + str(pkg / "private")).st_mode)
    assert not mode & (stat.S_IXOTH | stat.S_IROTH), oct(mode)
    assert stat.S_IMODE(os.stat(root + str(pkg)).st_mode) == 0o755      # the others as before


def test_the_working_folder_is_no_source_even_when_a_module_was_imported_from_it(tmp_path, monkeypatch):
    # the server runs with ``-m``: its first path is the grader's working folder (the course
    # folder, other batches' outputs), from which a top-level module may have been imported
    course = tmp_path / "course"
    course.mkdir()
    (course / "course_helper_for_the_tree.py").write_text("x = 1\n")
    monkeypatch.chdir(course)
    spec = importlib.util.spec_from_file_location("course_helper_for_the_tree",
                                                  course / "course_helper_for_the_tree.py")
    monkeypatch.setitem(sys.modules, spec.name, importlib.util.module_from_spec(spec))
    sources = chroot_tree.tree_sources()
    assert not any(chroot_tree._under(str(course), (s,)) for s in sources), sources


@pytest.mark.skipif("container" not in isolation.available_tiers(), reason="the container tier needs root")
def test_hidden_paths_given_once_through_are_hidden_by_the_server_too(monkeypatch):
    # the grader builds the batch's tree from them, then sends them: an iterator would be
    # spent by then, and the server would build a tree hiding nothing
    monkeypatch.delenv("GRADER_TREE", raising=False)
    hidden = os.path.dirname(pytest.__file__)
    server = ForkServer(preload=["json"], tier="container", hide=None)
    try:
        server.ready(iter([hidden]))
        root = chroot_tree.batch_root(server._confdir)
        assert os.path.isdir(root + chroot_tree.WORK_FOLDER)
        assert not os.path.lexists(root + hidden)
    finally:
        server.close()


def test_a_tree_the_grader_began_and_cut_short_is_built_anew(tmp_path, folders, monkeypatch):
    # no manifest yet: the server does not complete it, whatever it holds (a source /x/pk
    # and /x/pkg are different folders, however alike their names)
    pkg, extra = folders
    near = pkg.parent / "pk"
    near.mkdir()
    (near / "z.py").write_text("z = 0\n")
    root = str(tmp_path / "tree")
    _disk_full_at(monkeypatch, "z.py")
    with pytest.raises(OSError):
        chroot_tree.build_tree(root, [], sorted([str(extra), str(near)]))
    monkeypatch.undo()
    info = chroot_tree.build_tree(root, [str(pkg / "private")], [str(pkg)])
    chroot_tree.build_tree(str(tmp_path / "fresh"), [str(pkg / "private")], [str(pkg)])
    assert not info["reused"] and tree_entries(root) == tree_entries(str(tmp_path / "fresh"))


def test_a_hidden_source_hides_its_bytecode_even_when_written_after_the_lab_was_loaded(tmp_path, folders):
    # a lab hides a forbidden module's bytecode only if it exists when the lab is loaded;
    # the server's imports (its environment does not keep PYTHONDONTWRITEBYTECODE) may
    # write it while the tree is built
    pkg, _ = folders
    source = str(pkg / "a.py")
    compiled = [importlib.util.cache_from_source(source, optimization=level) for level in ("", 1, 2)]
    compiled.append(source + "c")
    os.makedirs(os.path.dirname(compiled[0]))
    for path in compiled:
        with open(path, "wb") as fh:
            fh.write(b"\0" * 16)
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, [source], [str(pkg)])
    assert [p for p in compiled + [source] if os.path.lexists(root + p)] == []


def test_a_reused_tree_is_the_one_asked_for_not_the_one_its_manifest_names(tmp_path, folders):
    # a kept tree moved (or copied with its manifest) elsewhere: the sandboxes chroot into
    # the folder given, not into wherever the tree was first built (which may be another)
    pkg, _ = folders
    first, moved = str(tmp_path / "first"), str(tmp_path / "moved")
    chroot_tree.build_tree(first, [], [str(pkg)])
    os.rename(first, moved)
    info = chroot_tree.build_tree(moved, [], [str(pkg)])
    assert info["reused"] and info["root"] == moved


@pytest.mark.parametrize("mode, served", [(0o666, False), (0o644, True)])
def test_a_file_whose_mode_changed_after_the_build_is_served_as_a_new_build_would(tmp_path, folders, mode, served):
    # a chmod moves no folder time and the link shares the file's inode: a kept tree
    # (GRADER_TREE) would go on serving a file made writable by others (the student would
    # write the host's module) and lack one made readable
    pkg, _ = folders
    target = pkg / "a.py"
    os.chmod(target, 0o600 if served else 0o644)       # what the tree is built from
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, [], [str(pkg)])
    os.chmod(target, mode)
    again = chroot_tree.build_tree(root, [], [str(pkg)])
    fresh = str(tmp_path / "fresh")
    chroot_tree.build_tree(fresh, [], [str(pkg)])
    assert not again["reused"] and tree_entries(root) == tree_entries(fresh)
    assert os.path.exists(root + str(target)) == served
    assert chroot_tree.build_tree(root, [], [str(pkg)])["reused"]


def _edit_manifest(root, change):
    """Rewrite the manifest of the tree at ``root`` with ``change`` applied to its JSON."""
    path = os.path.join(root, chroot_tree.MANIFEST)
    with open(path) as fh:
        manifest = json.load(fh)
    with open(path, "w") as fh:
        json.dump(change(manifest), fh)


@pytest.mark.parametrize("edit", ["no stamps", "a stamp cut short", "no digests", "not an object",
                                  "folder another user's", "folder writable by others",
                                  "manifest writable by others"])
def test_a_tree_whose_manifest_or_folder_cannot_be_trusted_is_built_anew(tmp_path, folders, edit):
    # a kept tree is reused on its manifest's word: one another user could write (a folder
    # made beforehand by the instructor's account) or that describes nothing is no tree of ours
    pkg, extra = folders
    root = str(tmp_path / "tree")
    chroot_tree.build_tree(root, [], [str(pkg)])
    planted = os.path.join(root + str(pkg), "planted.py")     # what that other user could add
    open(planted, "w").close()
    manifest = os.path.join(root, chroot_tree.MANIFEST)
    if edit == "no stamps":
        _edit_manifest(root, lambda m: dict(m, stamps=[]))
    elif edit == "a stamp cut short":
        _edit_manifest(root, lambda m: dict(m, stamps=m["stamps"] + [["x"]]))
    elif edit == "no digests":
        _edit_manifest(root, lambda m: {k: v for k, v in m.items() if k != "digests"})
    elif edit == "not an object":
        _edit_manifest(root, lambda m: [m])
    elif edit == "folder another user's":
        os.chown(root, 12345, 12345)
    elif edit == "folder writable by others":
        os.chmod(root, 0o777)
    else:
        os.chmod(manifest, 0o666)
    again = chroot_tree.build_tree(root, [], [str(pkg)])
    assert not again["reused"] and not os.path.exists(planted)
    st = os.lstat(root)
    assert (st.st_uid, stat.S_IMODE(st.st_mode)) == (os.geteuid(), 0o755)
    assert chroot_tree.build_tree(root, [], [str(pkg)])["reused"]
