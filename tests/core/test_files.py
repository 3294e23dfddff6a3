"""Outputs are all-or-nothing (also under SIGTERM/SIGINT) and never overwrite a user's file without --force."""

import os
import signal
import subprocess
import sys

import pytest

from mavplan.core.files import OutputSet, check_writable, write_atomic
from mavplan.errors import InputError


def test_refuses_existing_file_without_force(tmp_path):
    f = tmp_path / "plan.json"
    f.write_text("the user's file")
    with pytest.raises(InputError, match="already exists"):
        write_atomic(f, "new")
    assert f.read_text() == "the user's file"
    write_atomic(f, "new", force=True)
    assert f.read_text() == "new"


def test_a_missing_folder_is_created_and_a_directory_or_file_in_the_way_refused(tmp_path):
    f = tmp_path / "out" / "deeper" / "x.json"
    check_writable(f, force=False)  # a folder that can be created is fine
    write_atomic(f, "data")
    assert f.read_text() == "data"
    with pytest.raises(InputError, match="is a directory"):
        check_writable(tmp_path, force=True)
    (tmp_path / "plain").write_text("a file")
    with pytest.raises(InputError, match="is not a folder"):
        check_writable(tmp_path / "plain" / "x.json", force=False)


def test_failed_write_leaves_no_file_and_no_temp(tmp_path, monkeypatch):
    f = tmp_path / "out.waypoints"

    def boom(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(InputError, match="cannot write: disk full"):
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


# ------------------------------------------------------------------------------ OutputSet: all or nothing


def test_outputs_appear_together_and_nothing_before_commit(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "out" / "b.waypoints"
    with OutputSet() as outs:
        outs.claim(a)
        outs.claim(b)
        outs.add(a, "A")
        outs.add(b, b"B")
        assert list(tmp_path.iterdir()) == []  # nothing before commit, not even the folder
        assert outs.commit() == [a, b]
    assert a.read_text() == "A" and b.read_bytes() == b"B"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a.json", "b.waypoints", "out"]


def test_leaving_without_commit_writes_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with OutputSet() as outs:
            outs.add(tmp_path / "a.json", "A")
            raise RuntimeError("the solve failed")
    assert list(tmp_path.iterdir()) == []


def test_a_file_that_appears_during_the_work_stops_every_output(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.plan"
    outs = OutputSet()
    outs.claim(a)
    outs.claim(b)
    b.write_text("another process wrote this during the solve")
    outs.add(a, "A")
    outs.add(b, "B")
    with pytest.raises(InputError, match="b.plan: already exists"):
        outs.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.plan"]
    assert b.read_text().startswith("another process")


def test_two_outputs_naming_one_file_are_refused(tmp_path):
    outs = OutputSet()
    outs.claim(tmp_path / "a.json")
    with pytest.raises(InputError, match="two outputs name the same file"):
        outs.claim(tmp_path / "sub" / ".." / "a.json")


def test_a_failed_rename_puts_back_what_was_there(tmp_path, monkeypatch):
    old, new = tmp_path / "old.json", tmp_path / "new.json"
    old.write_text("the user's file")
    real_replace = os.replace
    calls = []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    outs = OutputSet(force=True)
    outs.add(old, "replaced")
    outs.add(new, "created")
    monkeypatch.setattr(os, "replace", second_fails)
    with pytest.raises(InputError, match="cannot write: No space left"):
        outs.commit()
    monkeypatch.setattr(os, "replace", real_replace)
    assert old.read_text() == "the user's file"  # the replaced file is back
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]  # the new one and every temp are gone


_WRITER = """
import os, signal, sys, time
from mavplan.core.files import OutputSet

real_fsync, real_replace = os.fsync, os.replace
mode = sys.argv[2]
if mode == "while-writing":
    def slow_fsync(fd):  # each temp file takes a while: the signal comes while they are being written
        real_fsync(fd)
        print("writing", flush=True)
        time.sleep(0.5)
    os.fsync = slow_fsync
else:
    def replace_then_signal(src, dst):  # the signal comes while the outputs are being renamed into place
        real_replace(src, dst)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
    os.replace = replace_then_signal
with OutputSet() as outs:
    for name in ("p.json", "p.waypoints", "p.plan", "p.geojson", "p.parm"):
        outs.add(os.path.join(sys.argv[1], name), "x" * 100000)
    outs.commit()
print("committed", flush=True)
"""


def _run_writer(tmp_path, mode, signum=None):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(out), mode], stdout=subprocess.PIPE, text=True)
    if signum is not None:
        assert proc.stdout.readline() == "writing\n"  # the first temp file is being written
        proc.send_signal(signum)
    stdout, _ = proc.communicate(timeout=30)
    return proc.returncode, stdout, out


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_while_writing_leaves_no_output_and_no_temporary_file(tmp_path, signum):
    code, stdout, out = _run_writer(tmp_path, "while-writing", signum)
    assert code == -signum and "committed" not in stdout  # the process ends the way the signal ends it
    assert not out.exists()  # no output, no .tmp, and not even the folder it created
    assert list(tmp_path.iterdir()) == []


def test_a_signal_while_renaming_waits_until_every_output_is_in_place(tmp_path):
    code, stdout, out = _run_writer(tmp_path, "while-renaming")
    assert code == -signal.SIGTERM and "committed" not in stdout
    assert sorted(p.name for p in out.iterdir()) == ["p.geojson", "p.json", "p.parm", "p.plan", "p.waypoints"]



def test_a_write_error_is_one_line_naming_the_output_not_its_temporary(tmp_path, monkeypatch):
    import tempfile

    def denied(*_a, **_k):
        raise PermissionError(13, "Permission denied", str(tmp_path / ".a.json.x1y2.tmp"))

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    outs = OutputSet()
    outs.add(tmp_path / "a.json", "A")
    with pytest.raises(InputError) as err:
        outs.commit()
    assert str(err.value) == f"{tmp_path / 'a.json'}: cannot write: Permission denied"
    assert list(tmp_path.iterdir()) == []
