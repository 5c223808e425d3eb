"""Session files (amd.teaching.session): what save may replace and what load accepts — symlinks, foreign
files, orphaned temporaries, kill -9, bad arrays and scalars, zip bombs, huge headers, broken members."""

from __future__ import annotations

import json
import os
import signal
import stat
import struct
import subprocess
import sys
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from amd.core.learner import BIT_GENERATORS
from amd.teaching.session import (ACTION_DIM, LIMITS, MAX_STEPS, TEMP_SUFFIX, SessionFileError, is_session_file,
                                  session_summary)
from amd.teaching.session import Session as _Session


class Session(_Session):
    """These tests exercise a session of DUDC, the paper's learner (the default is SESSION_LEARNER)."""

    def __init__(self, *args, learner: str = "dudc", **kw) -> None:
        super().__init__(*args, learner=learner, **kw)


# -- issue #12: what save may replace, what load accepts (items 7-10) ------------------------------

ALL_LEARNERS = ("dudc", "hcgs", "es", "es-confirm", "cma", "bisect")


def _session_file(tmp: Path, name: str = "s.npz", learner: str = "dudc", steps: int = 5,
                  target: object = "a") -> Path:
    s = Session(target=target, learner=learner, seed=3)
    rewards = np.random.default_rng(1).integers(-1, 2, steps)
    for r in rewards:
        s.reward(int(r))
    return s.save(tmp / name)


def _rewrite(src: Path, dst: Path, arrays: dict | None = None, meta: dict | None = None,
             drop: tuple = ()) -> Path:
    """Copy a session file, replacing members (``name -> array``) and session.json fields."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            key = item.filename[:-4] if item.filename.endswith(".npy") else item.filename
            if key in drop:
                continue
            if key in (arrays or {}):
                with zout.open(item.filename, "w") as fh:
                    np.lib.format.write_array(fh, np.asarray(arrays[key]), allow_pickle=False)
            elif item.filename == "session.json" and meta:
                data = json.loads(zin.read(item))
                for k, v in meta.items():
                    if isinstance(v, dict) and isinstance(data.get(k), dict):
                        data[k].update(v)
                    else:
                        data[k] = v
                zout.writestr(item.filename, json.dumps(data))
            else:
                zout.writestr(item, zin.read(item))
    return dst


def _member(path: Path, key: str) -> np.ndarray:
    with np.load(path, allow_pickle=False) as npz:
        return npz[key].copy()


def test_save_refuses_a_symlink_and_leaves_its_target(tmp_path: Path) -> None:
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me")
    link = tmp_path / "link.npz"
    link.symlink_to(precious)
    with pytest.raises(SessionFileError, match="symbolic link"):
        Session(seed=0).save(link)
    assert link.is_symlink() and precious.read_text() == "keep me"
    # also a symlink to a session file: the link is not a regular file
    target = _session_file(tmp_path)
    os.replace(link, tmp_path / "old-link")
    link.symlink_to(target)
    before = target.read_bytes()
    with pytest.raises(SessionFileError, match="symbolic link"):
        Session(seed=1).save(link)
    assert target.read_bytes() == before


def test_save_refuses_a_foreign_file_a_folder_and_a_fifo(tmp_path: Path) -> None:
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me")
    zipped = tmp_path / "other.zip"
    with zipfile.ZipFile(zipped, "w") as zf:
        zf.writestr("session.json", json.dumps({"format": "something-else"}))
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    (tmp_path / "folder.npz").mkdir()
    cases = [(precious, "not an amd session file"), (zipped, "not an amd session file"),
             (fifo, "a FIFO"), (tmp_path / "folder.npz", "a folder")]
    for path, match in cases:
        with pytest.raises(SessionFileError, match=match):
            Session(seed=0).save(path)
    assert precious.read_text() == "keep me" and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert is_session_file(_session_file(tmp_path)) and not is_session_file(precious)


def test_save_refuses_a_device_node(tmp_path: Path) -> None:
    node = tmp_path / "full.npz"
    try:
        os.mknod(node, stat.S_IFCHR | 0o600, os.makedev(1, 7))  # the numbers of /dev/full
    except PermissionError:
        pytest.skip("creating a device node needs root")
    with pytest.raises(SessionFileError, match="character device"):
        Session(seed=0).save(node)
    assert stat.S_ISCHR(os.lstat(node).st_mode)


def test_save_keeps_the_mode_of_the_file_it_replaces(tmp_path: Path) -> None:
    path = _session_file(tmp_path)
    os.chmod(path, 0o640)
    Session(seed=9).save(path)
    assert stat.S_IMODE(os.lstat(path).st_mode) == 0o640 and Session.load(path).seed == 9
    umask = os.umask(0o022)
    os.umask(umask)
    fresh = Session(seed=0).save(tmp_path / "fresh.npz")
    assert stat.S_IMODE(os.lstat(fresh).st_mode) == 0o666 & ~umask  # not mkstemp's 0600


def test_old_orphaned_temporaries_are_removed_on_the_next_save(tmp_path: Path) -> None:
    old = tmp_path / f".s.npz.0123456789ab{TEMP_SUFFIX}"
    young = tmp_path / f".s.npz.ba9876543210{TEMP_SUFFIX}"
    foreign = tmp_path / ".s.npz.0123456789ab.tmp"  # not our suffix
    for p in (old, young, foreign):
        p.write_bytes(b"partial")
    os.utime(old, (time.time() - 120, time.time() - 120))
    os.utime(foreign, (time.time() - 120, time.time() - 120))
    Session(seed=0).save(tmp_path / "other.npz")
    assert not old.exists() and young.exists() and foreign.exists()


_KILLED_SAVE = """
import sys, time
import numpy as np
from amd.teaching.session import Session
real = np.lib.format.write_array
calls = []
def slow(*args, **kwargs):
    calls.append(1)
    if len(calls) == 3:
        print("writing", flush=True)
        time.sleep(60)
    return real(*args, **kwargs)
np.lib.format.write_array = slow
Session(seed=0).save(sys.argv[1])
"""


def test_kill_9_during_save_leaves_an_orphan_the_next_save_removes(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_SAVE, str(tmp_path / "s.npz")],
                            stdout=subprocess.PIPE, env=env)
    try:
        assert proc.stdout.readline().strip() == b"writing"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    orphans = [p for p in tmp_path.iterdir() if p.name.endswith(TEMP_SUFFIX)]
    assert len(orphans) == 1 and not (tmp_path / "s.npz").exists()
    os.utime(orphans[0], (time.time() - 61, time.time() - 61))
    Session(seed=0).save(tmp_path / "s.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.npz"]


@pytest.mark.parametrize("member, value, match", [
    ("learner.position", np.full((1, ACTION_DIM), np.nan), "'position' must be finite"),
    ("learner.position", np.full((1, ACTION_DIM), 1.5), r"'position' must lie in \[0, 1\]"),
    ("learner.c", np.full((1, ACTION_DIM), 0.5), "unit vectors"),
    ("learner.d", np.array([np.inf]), "'d' must be finite"),
    ("learner.d", np.array([0.0]), r"'d' must lie in \[5e-10, 2\]"),
    ("learner.d", np.array([1e9]), r"'d' must lie in"),
    ("learner.t", np.array([0.5]), "whole numbers"),
    ("learner.bad_count", np.array([-1]), "'bad_count' must lie in"),
    ("learner.bad_count", np.array([1.0]), "dtype float64, expected int64"),
    ("learner._pending", np.full((1, ACTION_DIM), np.inf), "'_pending' must be finite"),
    ("history.attempts", np.full((5, ACTION_DIM), np.nan), "attempts and points"),
    ("history.step_lengths", np.full(5, -1.0), "step lengths"),
    ("history.distances", np.full(5, np.nan), "distances"),
    ("start_point", np.full(ACTION_DIM, np.inf), "start_point must be finite"),
])
def test_load_refuses_nan_inf_and_out_of_range_arrays(tmp_path: Path, member: str, value: np.ndarray,
                                                      match: str) -> None:
    bad = _rewrite(_session_file(tmp_path), tmp_path / "bad.npz", arrays={member: value})
    with pytest.raises(SessionFileError, match=match):
        Session.load(bad)


@pytest.mark.parametrize("learner, member, value, match", [
    ("es", "learner.sigma", np.array([np.nan]), "'sigma' must be finite"),
    ("es", "learner.sigma", np.array([0.0]), "'sigma' must lie in"),
    ("es-confirm", "learner.times_shown", np.array([7]), "'times_shown' must lie in"),
    ("hcgs", "learner.q", np.full((1, 30), np.inf), "'q' must be finite"),
    ("hcgs", "learner.queue", np.full((1, 5), 99), "'queue' must lie in"),
    ("bisect", "learner.cov", -np.eye(ACTION_DIM)[None], "positive semi-definite"),
    ("bisect", "learner.goods", np.array([9.0]), "'goods' must not exceed"),
    ("cma", "learner.history", np.full((1, 5), 3, dtype=np.int8), "rewards -1, 0 or 1"),
])
def test_load_checks_every_learners_arrays(tmp_path: Path, learner: str, member: str,
                                           value: np.ndarray, match: str) -> None:
    bad = _rewrite(_session_file(tmp_path, learner=learner), tmp_path / "bad.npz", arrays={member: value})
    with pytest.raises(SessionFileError, match=match):
        Session.load(bad)


@pytest.mark.parametrize("meta, match", [
    ({"version": True}, "format version True"),
    ({"seed": True}, "'seed' is missing or has the wrong type"),
    ({"attempt_id": 5.0}, "'attempt_id'"),
    ({"attempt_id": MAX_STEPS + 1}, r"'attempt_id' must be in \[0, 100000\]"),
    ({"learner_scalars": {"dim": True}}, "'dim' is missing or is not a int"),
    ({"learner_scalars": {"dim": 10**9}}, "one run of dimension 10"),
    ({"learner_scalars": {"config": json.dumps({"d0": 0.5, "bad_threshold": 10**9})}},
     r"'bad_threshold' = 1000000000 is outside"),
    ({"duration": "NaN"}, "wrong type"),
    ({"target": "x"}, "target must be one of"),
])
def test_load_checks_the_type_of_every_scalar(tmp_path: Path, meta: dict, match: str) -> None:
    bad = _rewrite(_session_file(tmp_path), tmp_path / "bad.npz", meta=meta)
    with pytest.raises(SessionFileError, match=match):
        Session.load(bad)


def test_nan_in_json_is_refused(tmp_path: Path) -> None:
    src = _session_file(tmp_path)
    bad = tmp_path / "nan.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "session.json":
                data = data.replace(b'"duration": 0.5', b'"duration": NaN')
            zout.writestr(item, data)
    with pytest.raises(SessionFileError, match="NaN, which is not a number"):
        Session.load(bad)


def test_rng_name_is_checked_before_anything_is_called(tmp_path: Path) -> None:
    for name in ("seed", "shuffle", "default_rng", "__class__"):
        bad = _rewrite(_session_file(tmp_path), tmp_path / "rng.npz",
                       meta={"learner_scalars": {"rng": json.dumps({"bit_generator": name})}})
        before = np.random.get_state()[1].copy()
        with pytest.raises(SessionFileError, match="one of \\('PCG64'"):
            Session.load(bad)
        np.testing.assert_array_equal(np.random.get_state()[1], before)  # np.random.seed() not called
    assert "PCG64" in BIT_GENERATORS


def test_a_huge_npy_header_is_refused_before_allocation(tmp_path: Path) -> None:
    """A 5 KB file whose position member claims 10^11 floats: a raw MemoryError before the fix."""
    src = _session_file(tmp_path)
    bad = tmp_path / "huge.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename == "learner.position.npy":
                with zout.open(item.filename, "w") as fh:
                    np.lib.format.write_array_header_1_0(
                        fh, {"descr": "<f8", "fortran_order": False, "shape": (10**11,)})
                    fh.write(b"\0" * 4096)
            else:
                zout.writestr(item, zin.read(item))
    assert bad.stat().st_size < 10_000
    tracemalloc.start()
    try:
        with pytest.raises(SessionFileError, match=r"declares shape \(100000000000,\)"):
            Session.load(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20


def _bomb(src: Path, dst: Path, megabytes: int) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item))
        with zout.open("history.extra.npy", "w") as fh:
            np.lib.format.write_array_header_1_0(
                fh, {"descr": "<f8", "fortran_order": False, "shape": (megabytes * 2**17,)})
            chunk = b"\0" * 2**20
            for _ in range(megabytes):
                fh.write(chunk)
    return dst


def test_a_zip_bomb_is_refused_without_unpacking_it(tmp_path: Path) -> None:
    bad = _bomb(_session_file(tmp_path), tmp_path / "bomb.npz", 200)
    assert bad.stat().st_size < 400_000
    tracemalloc.start()
    t0 = time.process_time()
    try:
        with pytest.raises(SessionFileError, match="unpacks to 209715328 bytes, more than the limit"):
            Session.load(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20 and time.process_time() - t0 < 2.0


def test_a_zip_bomb_that_lies_about_its_size_is_refused(tmp_path: Path) -> None:
    """The central directory claims 1 KB; the data inflates to 40 MB. Only the declared size is read."""
    bad = _bomb(_session_file(tmp_path), tmp_path / "liar.npz", 40)
    raw = bytearray(bad.read_bytes())
    with zipfile.ZipFile(bad) as zf:
        info = zf.getinfo("history.extra.npy")
    central = raw.rfind(b"PK\x01\x02" + raw[info.header_offset + 4: info.header_offset + 6])
    for offset in (central + 24, info.header_offset + 22):  # uncompressed size, both headers
        struct.pack_into("<I", raw, offset, 1024)
    bad.write_bytes(bytes(raw))
    tracemalloc.start()
    try:
        with pytest.raises(SessionFileError):
            Session.load(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20


def test_too_many_members_are_refused(tmp_path: Path) -> None:
    src = _session_file(tmp_path)
    bad = tmp_path / "many.npz"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item))
        for i in range(LIMITS["members"]):
            zout.writestr(f"history.x{i}.npy", b"")
    with pytest.raises(SessionFileError, match="members, more than the limit of 64"):
        Session.load(bad)


def test_a_cma_replay_of_a_million_steps_is_refused_at_once(tmp_path: Path) -> None:
    """534 KB replaying 10^6 CMA steps took 87 s of CPU; the step counters are now bounded."""
    src = _session_file(tmp_path, learner="cma")
    long = np.zeros((1, 10**6), dtype=np.int8)
    t0 = time.process_time()
    bad = _rewrite(src, tmp_path / "cma.npz", arrays={"learner.history": long})
    with pytest.raises(SessionFileError, match=r"history' has shape \(1, 1000000\), expected \(1, 5\)"):
        Session.load(bad)
    bad = _rewrite(src, tmp_path / "cma2.npz", arrays={"learner.history": long},
                   meta={"attempt_id": 10**6})
    with pytest.raises(SessionFileError, match="'attempt_id' must be in"):
        Session.load(bad)
    assert time.process_time() - t0 < 5.0


def test_a_huge_learner_config_is_refused_before_the_learner_is_built(tmp_path: Path) -> None:
    src = _session_file(tmp_path, learner="hcgs")
    with zipfile.ZipFile(src) as zf:
        config = json.loads(json.loads(zf.read("session.json"))["learner_scalars"]["config"])
    config["n_clusters"] = 10**9
    bad = _rewrite(src, tmp_path / "hcgs.npz", meta={"learner_scalars": {"config": json.dumps(config)}})
    with pytest.raises(SessionFileError, match="'n_clusters' = 1000000000 is outside"):
        Session.load(bad)


def test_load_refuses_a_fifo_a_folder_and_a_device_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    (tmp_path / "dir.npz").mkdir()
    for path, match in ((fifo, "a FIFO"), (tmp_path / "dir.npz", "a folder"),
                        (Path("/dev/zero"), "a character device")):
        with pytest.raises(SessionFileError, match=match):
            Session.load(path)


def test_deeply_nested_json_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "deep.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("session.json", "[" * 200_000 + "]" * 200_000)
    with pytest.raises(SessionFileError, match="nested too deeply|too large"):
        Session.load(bad)


@pytest.mark.parametrize("learner", ALL_LEARNERS)
def test_every_learner_round_trips_through_a_file(tmp_path: Path, learner: str) -> None:
    path = _session_file(tmp_path, learner=learner, steps=30)
    loaded, again = Session.load(path), Session.load(path)
    rewards = np.random.default_rng(2).integers(-1, 2, 100)
    for r in rewards:
        np.testing.assert_array_equal(loaded.attempt, again.attempt)
        loaded.reward(int(r))
        again.reward(int(r))
    assert loaded.iteration == 130


# -- "Trust, second pass" (1): the two kinds of broken file that escaped SessionFileError ----------
def _with_member(src: Path, dst: Path, name: str, data: bytes) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, data if item.filename == name else zin.read(item))
    return dst


def test_a_npy_header_that_ends_early_is_a_session_file_error(tmp_path: Path) -> None:
    """NumPy's header parser raised tokenize.TokenError ("EOF in multi-line statement")."""
    src = _session_file(tmp_path)
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10,"  # no closing brackets
    raw = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header) + 1) + header.encode() + b"\n" + b"\0" * 80
    bad = _with_member(src, tmp_path / "cut.npz", "start_point.npy", raw)
    with pytest.raises(SessionFileError, match=r"member 'start_point.npy' has a broken .npy header "
                                               r"\(TokenError") as info:
        Session.load(bad)
    assert "\n" not in str(info.value)
    assert session_summary(bad) is not None  # session.json itself is fine: the folder still lists it


def _set_flag(path: Path, name: str, flag: int, central: bool = True, local: bool = True) -> Path:
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo(name)
    if local:
        struct.pack_into("<H", raw, info.header_offset + 6, flag)
    if central:
        at = raw.find(b"PK\x01\x02")
        while at >= 0:
            name_len = struct.unpack_from("<H", raw, at + 28)[0]
            if raw[at + 46: at + 46 + name_len] == name.encode():
                struct.pack_into("<H", raw, at + 8, flag)
            at = raw.find(b"PK\x01\x02", at + 1)
    path.write_bytes(bytes(raw))
    return path


@pytest.mark.parametrize("member", ["history.rewards.npy", "session.json"])
@pytest.mark.parametrize("where", ["central", "both"])
def test_an_encrypted_member_is_a_session_file_error(tmp_path: Path, member: str, where: str) -> None:
    """zipfile raised RuntimeError ("... is encrypted, password required for extraction")."""
    bad = _set_flag(_session_file(tmp_path), member, 0x1, local=where == "both")
    with pytest.raises(SessionFileError, match=f"member '{member}' is encrypted"):
        Session.load(bad)
    assert (session_summary(bad) is None) == (member == "session.json")  # the folder skips it


def test_any_exception_inside_the_reader_is_a_one_line_session_file_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever a parser raises (here a made-up error with a newline) reaches the caller as a
    SessionFileError on one line; a MemoryError is the machine's and passes."""
    import amd.teaching.session_file as session_file

    src = _session_file(tmp_path)

    def broken(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
        raise ZeroDivisionError("first line\nsecond line")

    monkeypatch.setattr(session_file, "_read_npy", broken)
    with pytest.raises(SessionFileError,
                       match=r"corrupt or truncated file \(ZeroDivisionError: first line second line\)") as info:
        Session.load(src)
    assert "\n" not in str(info.value)

    def short(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
        raise MemoryError

    monkeypatch.setattr(session_file, "_read_npy", short)
    with pytest.raises(MemoryError):
        Session.load(src)

