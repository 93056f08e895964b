"""lexibench.atomic: a failed write leaves the old file and no temporary behind."""

import numpy as np
import pytest

from lexibench import atomic


def test_a_write_that_fails_midway_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "cache.json"
    atomic.write_json(target, {"v": 1})
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text('{"v": 2, "trunc')
            raise RuntimeError("killed mid-write")
    assert target.read_text() == '{"v": 1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache.json"]


def test_save_npz_writes_the_exact_name_and_round_trips(tmp_path):
    target = tmp_path / "sub" / "codes.npz"  # parent created
    atomic.save_npz(target, a=np.arange(3), b=np.array("key"))
    with np.load(target) as z:
        assert z["a"].tolist() == [0, 1, 2] and str(z["b"]) == "key"
    assert sorted(p.name for p in target.parent.iterdir()) == ["codes.npz"]


def test_temporaries_are_unique_so_concurrent_writers_do_not_share_one(tmp_path):
    target = tmp_path / "x.bin"
    with atomic.atomic_path(target) as t1, atomic.atomic_path(target) as t2:
        assert t1 != t2 and t1.parent == t2.parent == tmp_path
        t1.write_bytes(b"one")
        t2.write_bytes(b"two")
    assert target.read_bytes() == b"one"  # the outer block ends last and wins
    assert [p.name for p in tmp_path.iterdir()] == ["x.bin"]


def test_fsync_and_suffix(tmp_path):
    target = tmp_path / "plot.png"
    with atomic.atomic_path(target, suffix=".png", fsync=True) as tmp:
        assert tmp.name.endswith(".png")
        tmp.write_bytes(b"\x89PNG")
    assert atomic.write_bytes(tmp_path / "b", b"x", fsync=True).read_bytes() == b"x"


def test_the_written_file_has_the_umask_permissions_not_a_temporary_files_0600(tmp_path):
    import os

    old = os.umask(0o022)
    try:
        mode = atomic.write_text(tmp_path / "shared.json", "{}").stat().st_mode & 0o777
    finally:
        os.umask(old)
    assert mode == 0o644
