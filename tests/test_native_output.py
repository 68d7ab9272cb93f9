"""native_stderr: what a compiled library writes to descriptor 2 is written back, or handed to the caller's
message, on every exit; no descriptor is leaked; a process without stderr still works."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from elmap_cvx.robot import native_output
from elmap_cvx.robot.native_output import native_stderr


def _open_fds() -> set[str]:
    return set(os.listdir("/proc/self/fd"))


def test_success_writes_the_output_back(capfd):
    with native_stderr() as said:
        os.write(2, b"native: loaded\n")
        os.write(2, b"native: second line\n")
    assert said == []
    assert capfd.readouterr().err == "native: loaded\nnative: second line\n"


def test_a_silent_block_writes_nothing(capfd):
    with native_stderr() as said:
        pass
    assert said == [] and capfd.readouterr().err == ""


@pytest.mark.parametrize("error", [ValueError, RuntimeError])
def test_the_caller_s_error_gets_the_text_and_stderr_stays_clean(error, capfd):
    with pytest.raises(error):
        with native_stderr() as said:
            os.write(2, b"Error: XML_ERROR_PARSING_TEXT\n")
            raise error("bad")
    assert said == ["Error: XML_ERROR_PARSING_TEXT\n"]
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("error", [KeyError, MemoryError, KeyboardInterrupt])
def test_another_exception_writes_the_output_back(error, capfd):
    """Before: the text went only into the list, which the caller reads for ValueError/RuntimeError: lost."""
    with pytest.raises(error):
        with native_stderr() as said:
            os.write(2, b"native says: important\n")
            raise error("x")
    assert said == []
    assert capfd.readouterr().err == "native says: important\n"


def test_hand_over_names_the_exceptions_the_caller_folds_in(capfd):
    with pytest.raises(ValueError):
        with native_stderr(hand_over=()) as said:
            os.write(2, b"kept\n")
            raise ValueError("not handed over")
    assert said == [] and capfd.readouterr().err == "kept\n"
    with pytest.raises(KeyError):
        with native_stderr(hand_over=(KeyError,)) as said:
            os.write(2, b"folded\n")
            raise KeyError("handed over")
    assert said == ["folded\n"] and capfd.readouterr().err == ""


def test_a_partial_write_is_continued(capfd, monkeypatch):
    """os.write may write fewer bytes than given; the write-back loops until all are out."""
    real_write = os.write
    text = b"".join(b"line %d of the parser's output\n" % k for k in range(40))
    calls = []

    def three_bytes(fd: int, data) -> int:
        calls.append(fd)
        return real_write(fd, bytes(data[:3]))

    monkeypatch.setattr(native_output.os, "write", three_bytes)
    with native_stderr():
        real_write(2, text)
    monkeypatch.undo()
    assert capfd.readouterr().err == text.decode()
    assert len(calls) == -(-len(text) // 3)


def test_sys_stderr_none_with_descriptor_2_open(capfd, monkeypatch):
    monkeypatch.setattr(sys, "stderr", None)
    with native_stderr() as said:
        os.write(2, b"still caught\n")
    monkeypatch.undo()
    assert said == [] and capfd.readouterr().err == "still caught\n"


_CHILD = textwrap.dedent(
    """
    import os, sys
    assert sys.stderr is None, sys.stderr
    from elmap_cvx.robot.native_output import native_stderr
    from elmap_cvx.robot.model import RobotModel, UR5e
    with native_stderr() as said:
        pass
    print("empty block", said)
    try:
        with native_stderr() as said:
            raise ValueError("x")
    except ValueError:
        print("error block", said)
    robot = UR5e()
    print("ur5e joints", len(robot.joint_names))
    try:
        RobotModel("garbage")
    except ValueError as exc:
        print("invalid urdf:", str(exc).split(" (")[0])
    try:
        os.fstat(2)
        print("descriptor 2 open")
    except OSError:
        print("descriptor 2 closed")
    """
)


def test_a_process_without_stderr_builds_the_robot():
    """With descriptor 2 closed (``2>&-``) Python sets sys.stderr = None; ``sys.stderr.flush()`` raised
    AttributeError, so every RobotModel / UR5e construction failed."""
    done = subprocess.run(
        [sys.executable, "-c", _CHILD],
        stdout=subprocess.PIPE,
        preexec_fn=lambda: os.close(2),  # a child without descriptor 2 (as after 2>&-)
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout
    assert done.stdout.splitlines() == [
        "empty block []",
        "error block []",
        "ur5e joints 6",
        "invalid urdf: <URDF string>: not a valid URDF",
        "descriptor 2 closed",
    ]


def _fail_once(real, fail_on: int):
    """``real`` that raises OSError on call number ``fail_on`` (1-based) and works otherwise."""
    count = [0]

    def wrapped(*args):
        count[0] += 1
        if count[0] == fail_on:
            raise OSError(24, "Too many open files")
        return real(*args)

    return wrapped


@pytest.mark.parametrize("broken", ["none", "tempfile", "dup", "dup2"])
@pytest.mark.parametrize("outcome", ["return", "handed", "other"])
def test_no_descriptor_is_leaked(broken, outcome, capfd, monkeypatch):
    """Before: a failing temporary file after os.dup(2) leaked the duplicate (and raised)."""
    if broken == "tempfile":
        monkeypatch.setattr(
            native_output.tempfile, "TemporaryFile", _fail_once(native_output.tempfile.TemporaryFile, 1)
        )
    elif broken == "dup":
        monkeypatch.setattr(native_output.os, "dup", _fail_once(os.dup, 1))
    elif broken == "dup2":
        monkeypatch.setattr(native_output.os, "dup2", _fail_once(os.dup2, 1))
    before = _open_fds()
    errors = {"return": None, "handed": ValueError, "other": KeyError}
    for _ in range(5 if broken == "none" else 1):
        try:
            with native_stderr() as said:
                os.write(2, b"out\n")
                if errors[outcome] is not None:
                    raise errors[outcome]("x")
        except (ValueError, KeyError):
            pass
    monkeypatch.undo()
    assert _open_fds() == before
    captured = outcome == "handed" and broken == "none"
    assert said == (["out\n"] if captured else [])
    repeats = 5 if broken == "none" else 1
    assert capfd.readouterr().err == ("" if captured else "out\n" * repeats)
