"""Atomic, no-clobber result writing."""

import os

import pytest

from uavuq_bayes import io
from uavuq_bayes.errors import InputError


def test_failed_writer_leaves_no_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.csv"

    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")

    with pytest.raises(RuntimeError):
        io.atomic_write(target, broken)
    assert list(tmp_path.iterdir()) == []


def test_existing_result_kept_unless_forced(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(InputError, match="already exists"):
        io.atomic_write(target, lambda tmp: tmp.write_text("new"))
    assert target.read_text() == "old"
    io.atomic_write(target, lambda tmp: tmp.write_text("new"), force=True)
    assert target.read_text() == "new"


def test_written_files_get_the_umask_mode_not_mkstemp_0600(tmp_path):
    target = io.atomic_write(tmp_path / "a" / "out.txt", lambda tmp: tmp.write_text("x"))
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_outputs_refuse_a_clash_a_folder_and_a_path_below_a_file_before_writing(tmp_path):
    outputs = io.Outputs(force=True)
    outputs.add(tmp_path / "run" / "a.csv", "--out")
    with pytest.raises(InputError, match=r"--plot .*a.csv: the same file as --out"):
        outputs.add(tmp_path / "run" / ".." / "run" / "a.csv", "--plot")
    (tmp_path / "folder").mkdir()
    with pytest.raises(InputError, match="is a folder, not a file"):
        outputs.add(tmp_path / "folder", "--out")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        outputs.add(tmp_path / "file" / "b.csv", "--out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "folder"]  # nothing made


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_outputs_refuse_a_folder_that_cannot_be_written(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(InputError, match="cannot write in"):
            io.Outputs().add(locked / "new" / "a.csv", "--out")
    finally:
        locked.chmod(0o700)


def test_outputs_appear_together_or_not_at_all(tmp_path):
    a, b = tmp_path / "new" / "a.csv", tmp_path / "new" / "b.png"
    with pytest.raises(RuntimeError), io.Outputs() as outputs:
        outputs.add(a)
        outputs.add(b)
        assert not a.parent.exists()  # folders are made only when written into
        outputs.write(a, lambda tmp: tmp.write_text("a"))
        raise RuntimeError("the plot failed")
    assert list(tmp_path.iterdir()) == []  # no file, no temporary, no folder made for them
    with io.Outputs() as outputs:
        outputs.write(a, lambda tmp: tmp.write_text("a"))
        outputs.write(b, lambda tmp: tmp.write_text("b"))
        assert not a.exists() and not b.exists()  # published only at the end
    assert a.read_text() == "a" and b.read_text() == "b"
    assert sorted(p.name for p in a.parent.iterdir()) == ["a.csv", "b.png"]


def test_discard_pending_removes_the_temporaries_in_flight(tmp_path):
    outputs = io.Outputs()
    outputs.write(tmp_path / "new" / "a.csv", lambda tmp: tmp.write_text("half"))
    assert len(list((tmp_path / "new").iterdir())) == 1
    io.discard_pending()
    assert list(tmp_path.iterdir()) == []  # the temporary and the folder made for it
