"""Every bad command line of ``hapteleop`` is one line on stderr, ``hapteleop COMMAND: error:
...``, never a traceback: exit 2 for a bad option value, refused by the parser before any heavy
import or process start; exit 1 for what the command finds when it runs (a missing file, a
folder where a file belongs, a start outside the arena, no haptic SDK). A reader that closes
stdout (``hapteleop log-info FILE | head``) ends the command quietly with 141.

The option table runs in this process through the parser, then all of it once through
:func:`station.cli.main` in a fresh interpreter (which also shows that nothing heavy got
imported). The checks that ``fly``, ``train`` and ``drone`` make before starting anything run in
a fresh interpreter too: without them those commands would start their processes or serve
forever, and the subprocess's timeout bounds that."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import WriterOptions
from station import cli
from station.cli import build_parser, main
from station.testdata.synthetic_log import LogRates, synthetic_flight, write_synthetic_log

REPO_ROOT = Path(__file__).resolve().parents[2]

BAD_OPTIONS = [
    # (argv, part of the message); {tmp} is a fresh folder holding file.txt and dir/
    (["drone", "--sim", "--seed", "-1"], "argument --seed: must be an integer in 0..4294967295"),
    (["drone", "--sim", "--seed", "4294967296"], "argument --seed"),
    (["drone", "--sim", "--seed", "1.5"], "argument --seed"),
    (["simulate", "--out", "{tmp}/s", "--seed", "-1"], "argument --seed"),
    (["experiment", "--out", "{tmp}/e", "--seed", "-1"], "argument --seed"),
    (
        ["experiment", "--out", "{tmp}/e", "--k-e", "-5"],
        "argument --k-e: must be a finite number >= 0 N/m",
    ),
    (["experiment", "--out", "{tmp}/e", "--k-e", "stiff"], "argument --k-e: must be a finite"),
    (["experiment", "--out", "{tmp}/e", "--k-e", "inf"], "argument --k-e"),
    (["train", "--seed", "-1"], "argument --seed"),
    (["train", "--foxglove", "0"], "argument --foxglove: a TCP port is 1–65535"),
    (["fly", "--foxglove", "port"], "argument --foxglove"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--seed", "-1"], "argument --seed"),
    (["drone", "--sim", "--start=nan,0,0"], "argument --start: wants X,Y,YAW_DEG"),
    (["drone", "--sim", "--start=0,inf,0"], "argument --start"),
    (["drone", "--fc", "udp:x"], "argument --fc: wants mavlink:URL"),
    (["drone", "--sim", "--fc", "mavlink:udpout:127.0.0.1:9"], "not allowed with argument"),
    (["drone", "--camera", "bogus"], "argument --camera"),
    (["fc-sim"], "--mavlink"),
    (["drone", "--sim", "--start=1,2"], "argument --start"),
    (["drone", "--sim", "--bind", "tcp://127.0.0.1:"], "argument --bind: bad endpoint"),
    (["drone", "--sim", "--bind", ":"], "argument --bind"),
    (["drone", "--sim", "--bind", "tcp://0.0.0.0"], "wants tcp://HOST:PORT"),
    (["drone", "--sim", "--bind", "tcp://127.0.0.1:0"], "port must be in 1..65534"),
    (["drone", "--sim", "--bind", "tcp://127.0.0.1:65535"], "argument --bind"),
    (["drone", "--sim", "--bind", "udp://127.0.0.1:5555"], "only tcp://"),
    (["drone", "--sim", "--bind", "tcp://a b:5555"], "bad host"),
    (["drone", "--sim", "--camera", "1x1"], "argument --camera"),
    (["drone", "--sim", "--velocity-source", "truth"], "argument --velocity-source"),
    (["drone", "--sim", "--realtime", "--fast"], "not allowed with argument --realtime"),
    (["simulate", "--out", "{tmp}/s", "--duration", "inf"], "argument --duration"),
    (["simulate", "--out", "{tmp}/s", "--duration", "nan"], "argument --duration"),
    (["simulate", "--out", "{tmp}/s", "--duration", "-1"], "argument --duration"),
    (["simulate", "--out", "{tmp}/s", "--duration", "1e9"], "(0, 3600] s"),
    (["simulate"], "required: --out"),
    (["train", "--quit-after", "nan"], "argument --quit-after: must be a finite number"),
    (["train", "--quit-after", "-1"], "argument --quit-after"),
    (["train", "--quit-after", "0"], "argument --quit-after"),
    (["train", "--quit-after", "inf"], "argument --quit-after"),
    (["train", "--gamepad-layout", "joy"], "argument --gamepad-layout"),
    (["fly", "--drone", "tcp://127.0.0.1:"], "argument --drone: bad endpoint"),
    (["fly", "--drone", "ipc:///tmp/x"], "only tcp://"),
    (["fly", "--device", "phantom"], "argument --device"),
    (["device-info", "--min-rate", "-5"], "argument --min-rate: must be a finite number >= 0"),
    (["device-info", "--min-rate", "nan"], "argument --min-rate"),
    (["device-info", "--duration", "inf"], "argument --duration"),
    (["device-info", "--index", "-2"], "argument --index: must be an integer in -1..127"),
    (["camera-info", "--camera", "webcam:0"], "argument --camera: camera 'webcam:0': unknown kind"),
    (["camera-info", "--camera", "sequence"], "argument --camera: camera 'sequence': wants"),
    (["camera-info", "--camera", "realsense", "--duration", "0"], "argument --duration"),
    (["replay", "f.mcap", "--window", "inf"], "argument --window: must be a finite number"),
    (["replay", "f.mcap", "--window", "0"], "argument --window"),
    (["replay", "f.mcap", "--window", "601"], "(0, 600] s"),
    (["replay", "f.mcap", "--panel", "radar"], "argument --panel"),
    (["vo-eval", "seq", "--out", "o.txt", "--max-frames", "-2"], "argument --max-frames"),
    (["vo-eval", "seq", "--out", "o.txt", "--depth-scale", "0"], "argument --depth-scale"),
    (["vo-eval", "seq", "--out", "o.txt", "--depth-scale", "inf"], "argument --depth-scale"),
    (["vo-eval", "seq", "--out", "o.txt", "--finest-level", "2"], "argument --finest-level"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--rate", "0"], "argument --rate"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--rate", "nan"], "argument --rate"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--yaw", "inf"], "argument --yaw"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--pitch", "91"], "argument --pitch"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--offset", "-1"], "--offset"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--duration", "nan"], "--duration"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--start=1,2,nan"], "wants X,Y,Z"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--start=1,2"], "wants X,Y,Z"),
    (["render-sequence", "--trajectory", "t", "--out", "o", "--start=a,b,c"], "wants X,Y,Z"),
    (["log-info"], "required: file"),
    (["recover"], "required: file"),
    (["keys"], "required: --out"),
    (["keys", "--out", "{tmp}", "--name"], "argument --name: expected one argument"),
]

RUN_TIME_ERRORS = [
    (["recover", "{tmp}/dir"], "{tmp}/dir is a folder, not a file"),
    (["recover", "{tmp}/missing.mcap"], "no such file: {tmp}/missing.mcap"),
    (["log-info", "{tmp}/dir"], "{tmp}/dir is a folder, not a file"),
    (["log-info", "{tmp}/missing.mcap"], "no such file: {tmp}/missing.mcap"),
    (["keys", "--out", "{tmp}/file.txt"], "{tmp}/file.txt exists and is not a folder"),
    (["simulate", "--out", "{tmp}/file.txt"], "{tmp}/file.txt exists and is not a folder"),
    (["render-sequence", "--trajectory", "{tmp}/dir", "--out", "{tmp}/r"], "is a folder"),
    (
        ["render-sequence", "--trajectory", "{tmp}/file.txt", "--out", "{tmp}/file.txt"],
        "{tmp}/file.txt exists and is not a folder",
    ),
    (["vo-eval", "{tmp}/dir", "--out", "{tmp}/dir"], "{tmp}/dir is a folder: give the name"),
    (
        ["vo-eval", "{tmp}/dir", "--out", "{tmp}/o.txt", "--distortion", "nan,0,0,0,0"],
        "--distortion wants K1,K2,P1,P2,K3",
    ),
    (["replay", "{tmp}/f.mcap", "--export-csv", "{tmp}/dir"], "{tmp}/dir is a folder"),
    (["replay", "{tmp}/f.mcap", "--screenshot", "{tmp}/dir"], "{tmp}/dir is a folder"),
    (["score", "{tmp}/missing.mcap"], "{tmp}/missing.mcap: no such flight log"),
    (["score", "{tmp}/file.txt"], "{tmp}/file.txt"),
    (["history", "--everyone", "--trainee", "ann"], "--everyone and --trainee exclude each"),
    (["history", "--db", "{tmp}/none.db"], "{tmp}/none.db: no such history database"),
]

STARTING_COMMANDS = [
    (["fly", "--device", "omega", "--no-record"], "HAPTELEOP_DHD_LIBRARY={tmp}/libdhd.so.3"),
    (["fly", "--device", "mock", "--log-dir", "{tmp}/file.txt"], "is not a folder"),
    (["train", "--log-dir", "{tmp}/file.txt"], "{tmp}/file.txt exists and is not a folder"),
    (["train", "--scenario", "nope"], "unknown scenario 'nope' (known: approach, corridor"),
    (["train", "--scenario", "approach", "--arena", "corridor"], "conflicts with scenario"),
    (["drone", "--sim", "--start=1e9,0,0"], "--start 1e+09,0 is not free floor in arena 'paper'"),
    (["drone", "--fc", "mavlink:bogus"], "MAVLink URL 'bogus' must start with one of"),
    (["drone", "--fc", "mavlink:udpout:127.0.0.1:9", "--wait-for-station"], "it needs --sim"),
    (["drone", "--camera", "sim:tcp://127.0.0.1:9"], "is a camera source: it needs --fc"),
    (["fc-sim", "--mavlink", "/dev/ttyNOPE,921600"], "cannot open MAVLink /dev/ttyNOPE"),
    (["drone", "--sim", "--start=0,0,0"], "inside a box"),
    (["drone", "--sim", "--start=-3.5,0,0", "--fast"], "outside its room x -3..3 m, y -2..2 m"),
    (
        ["drone", "--sim", "--secret-key", "{tmp}/none.key_secret", "--authorized-keys", "{tmp}"],
        "no such file: {tmp}/none.key_secret",
    ),
    (
        ["drone", "--sim", "--secret-key", "{tmp}/file.txt", "--authorized-keys", "{tmp}/no"],
        "{tmp}/no: no such folder",
    ),
]
"""Checks of ``fly`` (here pointed at a Force Dimension SDK library that is not there),
``train`` and ``drone`` before they start anything."""


@pytest.fixture
def tmp(tmp_path: Path, monkeypatch) -> str:
    """``tmp_path`` with ``file.txt`` and ``dir/`` in it, and its own settings."""
    (tmp_path / "file.txt").write_text("not what the command wants\n")
    (tmp_path / "dir").mkdir()
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    return str(tmp_path)


def _assert_one_line(err: str, command: str, message: str) -> None:
    prefix = f"hapteleop {command}: error: " if command else "hapteleop: error: "
    assert err.startswith(prefix) and err.count("\n") == 1 and err.endswith("\n"), err
    assert message in err and "Traceback" not in err, err


def _ids(table: list[tuple[list[str], str]]) -> list[str]:
    return [" ".join(argv) for argv, _ in table]


@pytest.mark.parametrize(("argv", "message"), BAD_OPTIONS, ids=_ids(BAD_OPTIONS))
def test_the_parser_refuses_a_bad_option_in_one_line(argv, message, tmp, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([a.format(tmp=tmp) for a in argv])
    assert exit_info.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    _assert_one_line(err, argv[0], message)


@pytest.mark.parametrize("argv", [[], ["fly-away"]], ids=repr)
def test_a_missing_or_unknown_command_is_one_line(argv, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    _assert_one_line(capsys.readouterr().err, "", "COMMAND")


@pytest.mark.parametrize(("argv", "message"), RUN_TIME_ERRORS, ids=_ids(RUN_TIME_ERRORS))
def test_what_the_command_finds_is_one_line_and_exit_1(argv, message, tmp, capsys) -> None:
    assert main([a.format(tmp=tmp) for a in argv]) == 1
    _assert_one_line(capsys.readouterr().err, argv[0], message.format(tmp=tmp))


def test_a_broken_pipe_that_is_not_stdout_stays_an_error(monkeypatch, capsys) -> None:
    def run(args) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("drone_link.commands.keys.run", run)
    assert main(["keys", "--out", "x"]) == 1
    _assert_one_line(capsys.readouterr().err, "keys", "Broken pipe")


FRESH_INTERPRETER = """
import contextlib, io, json, sys
from station.cli import main
results = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    results.append((code, err.getvalue()))
heavy = [m for m in ("numpy", "zmq", "PySide6", "cv2") if m in sys.modules]
print(json.dumps([results, heavy]))
"""
"""Runs ``main`` on each command line of ``argv[1]`` (JSON) in one interpreter; prints the exit
codes, what each wrote on stderr, and which heavy modules got imported."""


def _fresh_interpreter(
    table: list[tuple[list[str], str]], tmp: str
) -> tuple[list[tuple[int, str]], list[str]]:
    argvs = [[a.format(tmp=tmp) for a in argv] for argv, _ in table]
    result = subprocess.run(
        [sys.executable, "-c", FRESH_INTERPRETER, json.dumps(argvs)],
        cwd=REPO_ROOT,
        env={**os.environ, "HAPTELEOP_DHD_LIBRARY": f"{tmp}/libdhd.so.3"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0 and result.stderr == "", result.stderr
    results, heavy = json.loads(result.stdout)
    assert len(results) == len(table)
    for (argv, message), (_, err) in zip(table, results, strict=True):
        _assert_one_line(err, argv[0], message.format(tmp=tmp))
    return results, heavy


def test_bad_options_fail_in_main_before_any_heavy_import(tmp: str) -> None:
    """All of :data:`BAD_OPTIONS` through ``main`` in one fresh interpreter: each exits 2,
    and numpy, pyzmq, Qt and OpenCV are still not imported afterwards."""
    results, heavy = _fresh_interpreter(BAD_OPTIONS, tmp)
    assert {code for code, _ in results} == {2}
    assert heavy == []


def test_fly_train_and_drone_check_before_starting_anything(tmp: str) -> None:
    """:data:`STARTING_COMMANDS`: exit 1 with one line each, and nothing else (no failing
    child process) reaches the interpreter's stderr."""
    results, _ = _fresh_interpreter(STARTING_COMMANDS, tmp)
    assert [code for code, _ in results] == [1] * len(STARTING_COMMANDS)


def test_a_negative_seed_from_the_console_is_one_line() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "station.cli", "drone", "--sim", "--seed", "-1"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and result.stdout == ""
    _assert_one_line(result.stderr, "drone", "argument --seed")


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("pipe") / "flight.mcap"
    items = synthetic_flight(1.0, np.random.default_rng(0), [], LogRates(camera_hz=0.0))
    write_synthetic_log(path, items, WriterOptions(max_chunk_duration_s=0.5))
    return path


@pytest.mark.parametrize(
    ("argv", "unbuffered"),
    [
        (["log-info", "LOG"], ""),
        (["log-info", "--json", "LOG"], "1"),
        (["--help"], ""),
    ],
    ids=["log-info", "log-info --json, unbuffered", "--help"],
)
def test_a_reader_that_goes_away_ends_the_command_quietly(argv, unbuffered, flight_log) -> None:
    """``hapteleop log-info FILE | head``: stdout's reader is gone before the first write
    (which is at the end with a buffered stdout, at the first line with PYTHONUNBUFFERED)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "station.cli",
            *[str(flight_log) if a == "LOG" else a for a in argv],
        ],
        cwd=REPO_ROOT,
        env={**env, "PYTHONUNBUFFERED": unbuffered} if unbuffered else env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert err == ""
    assert proc.returncode == cli.EXIT_READER_GONE == 141
