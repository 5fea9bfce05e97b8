"""Sharded grading and merging: the merged outputs are those of one unsharded run."""

import json
import shutil
from pathlib import Path

import pytest

from grader.cli import main
from grader.shards import PER_SHARD_FILES, parse_shard, select, shard_of
from grader.submissions import Submission
from grader_support import CORPUS_DIR, LAB_DIR, hostile_notebook, write_notebook

STUDENTS = ["alice", "bob", "carol", "dave", "erin", "frank", "gus"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    subs = tmp_path_factory.mktemp("subs")
    write_notebook(subs / "alice.ipynb", hostile_notebook(CORPUS_DIR / "change_cwd.cells"))
    write_notebook(subs / "bob.ipynb", hostile_notebook(CORPUS_DIR / "nan_inf.cells"))
    for name in STUDENTS[2:]:       # unreadable notebooks: graded as errors, no sandbox needed
        (subs / f"{name}.ipynb").write_text("{not json " + name)
    paths = sorted(str(p) for p in subs.iterdir())
    base = tmp_path_factory.mktemp("runs")
    common = ["--timeout", "3", "--memory", "256", "--gradescope", "-q"]
    assert main(["-q", "grade", str(LAB_DIR), *paths, "--out", str(base / "whole"), *common[:-1]]) == 0
    for i in (1, 2, 3):             # each shard given the paths in another order
        order = paths[i:] + paths[:i]
        assert main(["-q", "grade", str(LAB_DIR), *reversed(order), "--out", str(base / f"s{i}"),
                     "--shard", f"{i}/3", *common[:-1]]) == 0
    assert main(["-q", "merge", str(base / "s1"), str(base / "s2"), str(base / "s3"),
                 "--out", str(base / "merged")]) == 0
    return base


def _files(folder):
    return {str(p.relative_to(folder)): p for p in sorted(folder.rglob("*")) if p.is_file()}


def test_shards_partition_the_submissions_stably():
    subs = [Submission(s, s, b"", "") for s in STUDENTS * 3]
    parts = [select(subs, (i, 4)) for i in (1, 2, 3, 4)]
    assert sorted(s.student for p in parts for s in p) == sorted(STUDENTS * 3)
    for i, part in enumerate(parts, start=1):
        assert all(shard_of(s.student, 4) == i for s in part)
        assert [s.student for s in select(list(reversed(subs)), (i, 4))] == [s.student for s in reversed(part)]


def test_merged_outputs_equal_the_unsharded_run(runs):
    whole, merged = _files(runs / "whole"), _files(runs / "merged")
    # the per-shard summaries (attempt logs, LMS files) are kept per shard, not re-derived
    kept = {rel for rel in merged if rel.startswith("per-shard/")}
    assert {rel.split("/")[-1] for rel in kept} == {n for n in PER_SHARD_FILES if n in whole}
    assert {rel.split("/")[1] for rel in kept} == {"1", "2", "3"}
    for name in PER_SHARD_FILES:
        whole.pop(name, None)
    merged = {rel: p for rel, p in merged.items() if rel not in kept}
    assert set(whole) == set(merged)
    for rel, path in whole.items():
        if rel.startswith("results/"):
            a, b = json.loads(path.read_text()), json.loads(merged[rel].read_text())
            a.pop("elapsed_s"), b.pop("elapsed_s")
            assert a == b, rel
        else:
            assert path.read_bytes() == merged[rel].read_bytes(), rel
    shard_sizes = [len(json.loads((runs / f"s{i}" / "grades.json").read_text())["results"]) for i in (1, 2, 3)]
    assert sum(shard_sizes) == len(STUDENTS)


@pytest.mark.parametrize("text", ["0/3", "4/3", "1/0", "a/3", "2", "-1/3", "1/3/4"])
def test_nonsense_shards_are_refused(text, capsys, tmp_path):
    with pytest.raises(ValueError, match="shard must be"):
        parse_shard(text)
    assert main(["grade", str(LAB_DIR), str(tmp_path), "--out", str(tmp_path / "o"), f"--shard={text}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shard must be" in err[0]


def _copy(runs, tmp_path, name, edit):
    dst = tmp_path / name
    shutil.copytree(runs / "s2", dst)
    data = json.loads((dst / "grades.json").read_text())
    edit(data)
    (dst / "grades.json").write_text(json.dumps(data))
    return dst


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(lab_version="0" * 16), "lab version '0000000000000000' differs"),
    (lambda d: d.update(lab="radiator"), "lab 'radiator' differs from 'example'"),
    (lambda d: d.update(settings={"timeout": 9.0, "memory_mb": 256}), "settings"),
    (lambda d: d.update(shard=[2, 4]), "shard 2/4 is not one of 3 shards"),
    (lambda d: d.pop("shard"), "not a shard output"),
])
def test_merge_refuses_shards_of_different_runs(runs, tmp_path, capsys, edit, message):
    odd = _copy(runs, tmp_path, "odd", edit)
    assert main(["merge", str(runs / "s1"), str(odd), str(runs / "s3"), "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "m").exists()


def test_merge_refuses_a_missing_or_repeated_shard(runs, tmp_path, capsys):
    assert main(["merge", str(runs / "s1"), str(runs / "s3"), "--out", str(tmp_path / "m")]) == 2
    assert main(["merge", str(runs / "s1"), str(runs / "s1"), str(runs / "s3"), "--out", str(tmp_path / "m")]) == 2
    assert main(["merge", str(runs / "s1"), str(tmp_path), "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "shard 2 of 3 missing" in err[0] and "already given" in err[1] and "grades.json: not found" in err[2]


def test_the_slurm_script_grades_each_array_task_and_merges(runs, tmp_path):
    """The array body and the merge body of docs/cluster/slurm-array.sh, run as Slurm would."""
    import os
    import subprocess
    import sys
    script = Path(__file__).resolve().parents[1] / "docs" / "cluster" / "slurm-array.sh"
    subs = tmp_path / "subs"
    subs.mkdir()
    for name in STUDENTS:
        (subs / f"{name}.ipynb").write_text("{not json " + name)
    env = dict(os.environ, LAB=str(LAB_DIR), SUBMISSIONS=str(subs), OUT=str(tmp_path / "out"), SHARDS="2",
               GRADER=f"{sys.executable} -m grader", GRADER_ARGS="--timeout 3")
    for task in ("1", "2"):
        run = subprocess.run(["bash", str(script)], env=dict(env, SLURM_ARRAY_TASK_ID=task),
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
    run = subprocess.run(["bash", str(script)], env=dict(env, GRADER_MERGE="1"), capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    merged = json.loads((tmp_path / "out" / "grades.json").read_text())
    assert [r["student"] for r in merged["results"]] == sorted(STUDENTS) and "shard" not in merged
