"""Outputs are atomic and never overwrite a user's file without --force."""

import os

import pytest

from mavplan.errors import InputError
from mavplan.core.files import check_writable, write_atomic


def test_refuses_existing_file_without_force(tmp_path):
    f = tmp_path / "plan.json"
    f.write_text("the user's file")
    with pytest.raises(InputError, match="already exists"):
        write_atomic(f, "new")
    assert f.read_text() == "the user's file"
    write_atomic(f, "new", force=True)
    assert f.read_text() == "new"


def test_missing_folder_and_directory_are_refused(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        check_writable(tmp_path / "nope" / "x.json", force=False)
    with pytest.raises(InputError, match="is a directory"):
        check_writable(tmp_path, force=True)


def test_failed_write_leaves_no_file_and_no_temp(tmp_path, monkeypatch):
    f = tmp_path / "out.waypoints"

    def boom(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        write_atomic(f, "data")
    assert list(tmp_path.iterdir()) == []


def test_new_file_gets_umask_permissions_and_existing_keeps_its_own(tmp_path):
    old = os.umask(0o022)
    try:
        f = tmp_path / "new.waypoints"
        write_atomic(f, "x")
        assert f.stat().st_mode & 0o777 == 0o644
        os.chmod(f, 0o600)
        write_atomic(f, "y", force=True)
        assert f.stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)
