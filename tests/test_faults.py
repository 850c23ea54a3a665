"""Fault tests: a process killed while it writes leaves the previous file intact.

Each test starts a child Python process that writes through
funcnets.files (directly, or as the ``funcnets draw`` command), makes it stop at a chosen point (between writing the
temporary file and the rename, or in the middle of streaming the content), kills
it with SIGKILL, and checks what is left in the folder: the target holds the
previous content byte for byte, and the only other entry is the hidden
temporary file (a killed process cannot remove it; it never has the target's
name).
"""

import json
import os
import select
import signal
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")

#: Installed in the child before it writes: ``os.replace`` onto the target
#: announces READY (with the temporary file's name) and sleeps until killed.
STALL_REPLACE = textwrap.dedent(
    """
    import os, sys, time
    _target = os.path.realpath(sys.argv[1])
    _real_replace = os.replace

    def _stalled_replace(source, destination, *args, **kwargs):
        if os.path.realpath(destination) == _target:
            print("READY", source, flush=True)
            time.sleep(120)
        return _real_replace(source, destination, *args, **kwargs)

    os.replace = _stalled_replace
    """
)


#: The checkout under test, first on the child's path whatever its working folder.
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def child_environment():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [ROOT, env.get("PYTHONPATH")]))
    return env


#: Prepended to children that need only funcnets._io (the atomic writes of funcnets.files): registers an empty
#: ``funcnets`` package so that the import skips sympy, matplotlib and the rest.
LIGHT_IMPORT = textwrap.dedent(
    f"""
    import types
    _package = types.ModuleType("funcnets")
    _package.__path__ = [{os.path.join(ROOT, "funcnets")!r}]
    sys.modules["funcnets"] = _package
    """
)


def start_child(body, target, *args, light=False):
    """Start ``python -c STALL_REPLACE + body`` with sys.argv[1] = target.

    ``light=True`` for bodies that import only funcnets._io (see LIGHT_IMPORT).
    """
    code = STALL_REPLACE + (LIGHT_IMPORT if light else "") + textwrap.dedent(body)
    return subprocess.Popen(
        [sys.executable, "-c", code, str(target), *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=child_environment(),
    )


def wait_ready(child, timeout=180):
    """Return the words after READY on the child's stdout, or fail with its stderr.

    Other lines the child prints (the CLI's own output) are skipped.
    """
    seen = []
    while True:
        ready, _, _ = select.select([child.stdout], [], [], timeout)
        if not ready:
            child.kill()
            pytest.fail(f"the child never got to the stall point: {seen} {child.stderr.read()}")
        line = child.stdout.readline()
        if line.startswith("READY"):
            return line.split()[1:]
        if not line:
            child.kill()
            child.wait()
            pytest.fail(f"the child ended before the stall point: {seen} {child.stderr.read()}")
        seen.append(line)


def kill(child):
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    child.stdout.close()
    child.stderr.close()
    assert child.returncode == -signal.SIGKILL


def assert_only_target_and_hidden_temporary(folder, name, also=()):
    left = sorted(os.listdir(folder))
    assert name in left
    others = [entry for entry in left if entry != name and entry not in also]
    assert all(entry.startswith(f".{name}.") and entry.endswith(".tmp") for entry in others), left


def test_kill_between_writing_and_rename_keeps_previous_file(tmp_path):
    from funcnets.files import atomic_write

    target = tmp_path / "surface.json"
    previous = '{"version": 1, "coefficients": [1, 2, 3]}'
    atomic_write(target, previous)
    new = '{"version": 2, "coefficients": [' + ", ".join(["4.5"] * 20000) + "]}"
    child = start_child(
        """
        from funcnets._io import atomic_write
        atomic_write(sys.argv[1], sys.argv[2])
        """,
        target,
        new,
        light=True,
    )
    (temporary,) = wait_ready(child)
    # The stall is after the content is complete and synced, before the rename.
    with open(temporary, encoding="utf-8") as handle:
        assert handle.read() == new
    kill(child)
    assert target.read_text(encoding="utf-8") == previous
    assert_only_target_and_hidden_temporary(tmp_path, "surface.json")


def test_kill_while_streaming_keeps_previous_file(tmp_path):
    from funcnets.files import atomic_write

    target = tmp_path / "table.txt"
    previous = "x y\n" + "".join(f"{i} {i * i}\n" for i in range(100))
    atomic_write(target, previous)
    child = start_child(
        """
        import time
        from funcnets._io import atomic_open
        with atomic_open(sys.argv[1]) as handle:
            handle.write("x y\\n0 0\\n1 1\\n")
            handle.flush()
            print("READY", handle.name, flush=True)
            time.sleep(120)
            handle.write("never written\\n")
        """,
        target,
        light=True,
    )
    wait_ready(child)
    kill(child)
    assert target.read_text(encoding="utf-8") == previous
    assert_only_target_and_hidden_temporary(tmp_path, "table.txt")


def test_kill_before_first_write_creates_no_target(tmp_path):
    target = tmp_path / "new.json"
    child = start_child(
        """
        from funcnets._io import atomic_write
        atomic_write(sys.argv[1], "complete")
        """,
        target,
        light=True,
    )
    wait_ready(child)
    kill(child)
    assert not target.exists()
    assert all(entry.startswith(".new.json.") for entry in os.listdir(tmp_path))


def test_a_completed_child_replaces_the_file(tmp_path):
    """The control: without the kill, the same child does replace the file."""
    from funcnets.files import atomic_write

    target = tmp_path / "surface.json"
    atomic_write(target, "old")
    child = start_child(
        """
        from funcnets._io import atomic_write
        os.replace = _real_replace
        atomic_write(sys.argv[1], "new")
        print("READY done", flush=True)
        """,
        target,
        light=True,
    )
    wait_ready(child)
    child.wait(timeout=30)
    child.stdout.close()
    child.stderr.close()
    assert child.returncode == 0
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["surface.json"]


#: CLI runs that write one file: (argv with TARGET for the output, output name, magic bytes).
CLI_WRITERS = {
    "draw": (["draw", "associative", "-o", "TARGET"], "net.png", b"\x89PNG\r\n\x1a\n"),
    "fit-surface": (["fit-surface", "points.csv", "--size", "4x4", "-o", "TARGET"], "surface.json",
                    b'{"format"'),
}


def run_cli_child(argv, target):
    """Run the funcnets command ``argv`` in a child (cwd: the target's folder), stalled."""
    body = textwrap.dedent(
        """
        import json
        from funcnets.cli import main
        os.chdir(os.path.dirname(sys.argv[1]))
        argv = [sys.argv[1] if a == "TARGET" else a for a in json.loads(sys.argv[2])]
        status = main(argv)
        print("READY", status, flush=True)
        """
    )
    return start_child(body, target, json.dumps(argv))


@pytest.mark.parametrize("command", sorted(CLI_WRITERS))
def test_cli_killed_while_writing_keeps_the_previous_output(tmp_path, command):
    import numpy as np

    argv, name, magic = CLI_WRITERS[command]
    s, t = np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8))
    np.savetxt(tmp_path / "points.csv", np.column_stack([s.ravel(), t.ravel(), (s * t).ravel()]),
               delimiter=",", header="x,y,z", comments="")
    target = tmp_path / name
    previous = magic + b" the output of an earlier run"
    target.write_bytes(previous)
    second = run_cli_child(argv, target)
    (temporary,) = wait_ready(second)
    with open(temporary, "rb") as handle:
        assert handle.read().startswith(magic)  # the new output was complete, not yet renamed
    kill(second)
    assert target.read_bytes() == previous
    assert_only_target_and_hidden_temporary(tmp_path, name, also=("points.csv",))
