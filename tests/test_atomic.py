import os

import numpy as np
import pytest

from core.atomic import write_atomically


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "cache.npz"
    np.savez(target, a=np.arange(3))

    def broken(tmp):
        np.savez(tmp, a=np.zeros(5))
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomically(target, broken)
    with np.load(target) as data:
        assert data["a"].tolist() == [0, 1, 2]
    assert os.listdir(tmp_path) == ["cache.npz"]


def test_a_write_lands_under_the_exact_name_with_ordinary_permissions(tmp_path):
    target = tmp_path / "sub" / "weights.npz"
    write_atomically(target, lambda tmp: np.savez(tmp, a=np.ones(2)))
    assert os.listdir(tmp_path / "sub") == ["weights.npz"]  # savez did not append a second .npz
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(target).st_mode & 0o777 == 0o666 & ~umask
