"""Fault tests: a process killed while it writes leaves the previous file intact.

Each test starts a child Python process that writes through
funcnets.files (directly, or as a ``funcnets`` command), makes it stop at a
chosen point (between writing the temporary file and the rename, or in the
middle of streaming the content), kills it with SIGKILL, and checks what is
left in the folder: the target holds the previous content byte for byte, and
the only new entry is the hidden temporary file (a killed process cannot
remove it; it never has the target's name).

The test and the child meet at the stall point by a message, never by a
sleep: the child prints ``READY`` there and then blocks until it is killed (or
until the test's end closes its stdin, when it exits without writing on), and
a thread reads the child's lines as they come, so the test sees ``READY`` as
soon as it is printed, however the child's output is buffered and however
late the test gets the processor.
"""

import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time

import pytest

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")

#: Installed in the child before it writes.  ``_stall(*words)`` prints READY and the words, then
#: blocks on stdin: the test kills the child there; should the test end first (stdin closes), the
#: child exits at once, so it never goes on to finish the write behind the test's back.
#: ``os.replace`` onto the target stalls, announcing the temporary file's name.
STALL_REPLACE = textwrap.dedent(
    """
    import os, sys
    _target = os.path.realpath(sys.argv[1])
    _real_replace = os.replace

    def _stall(*words):
        print("READY", *words, flush=True)
        sys.stdin.read()
        os._exit(3)

    def _stalled_replace(source, destination, *args, **kwargs):
        if os.path.realpath(destination) == _target:
            _stall(source)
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
    The child's stdout lines go to the queue ``child.lines`` (None at its
    end), read by a thread; its stderr to a file (``child.errors``), so that
    no pipe the test does not read can fill and block it.
    """
    code = STALL_REPLACE + (LIGHT_IMPORT if light else "") + textwrap.dedent(body)
    errors = tempfile.TemporaryFile()
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(target), *map(str, args)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=errors,
        text=True,
        env=child_environment(),
    )
    child.errors, child.lines = errors, queue.Queue()
    child.reader = threading.Thread(target=_forward_lines, args=(child.stdout, child.lines), daemon=True)
    child.reader.start()
    return child


def _forward_lines(stream, lines):
    for line in stream:
        lines.put(line)
    lines.put(None)


def wait_ready(child, timeout=180):
    """Return the words after READY on the child's stdout, or fail with its output.

    Other lines the child prints (the CLI's own output) are skipped.
    """
    seen, deadline = [], time.monotonic() + timeout
    while True:
        try:
            line = child.lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            end(child, kill_it=True)
            pytest.fail(f"the child printed no READY in {timeout} s: {seen} {stderr_of(child)}")
        if line is None:
            end(child)
            pytest.fail(f"the child ended without stalling where it renames a file onto its target "
                        f"(it wrote the target some other way): {seen} {stderr_of(child)}")
        if line.startswith("READY"):
            return line.split()[1:]
        seen.append(line)


def end(child, kill_it=False):
    """Wait for ``child`` (killed first with ``kill_it``) and release its pipes and reader."""
    if kill_it:
        child.send_signal(signal.SIGKILL)
    child.wait(timeout=60)
    child.reader.join(timeout=60)
    child.stdin.close()
    child.stdout.close()


def stderr_of(child):
    child.errors.seek(0)
    text = child.errors.read().decode("utf-8", "replace")
    child.errors.close()
    return text


def kill(child):
    end(child, kill_it=True)
    child.errors.close()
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
        from funcnets._io import atomic_open
        with atomic_open(sys.argv[1]) as handle:
            handle.write("x y\\n0 0\\n1 1\\n")
            handle.flush()
            _stall(handle.name)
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
    assert wait_ready(child) == ["done"]
    end(child)
    assert stderr_of(child) == ""
    assert child.returncode == 0
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["surface.json"]


def test_a_child_that_never_stalls_is_reported(tmp_path):
    """The check the CLI cases rely on: a writer that does not rename onto the target fails the wait."""
    target = tmp_path / "table.txt"
    child = start_child("open(sys.argv[1], 'w').write('in place')", target, light=True)
    with pytest.raises(pytest.fail.Exception, match="without stalling where it renames"):
        wait_ready(child)
    assert child.returncode == 0


# ------------------------------------------------------------------ the commands
def _png(path):
    with open(path, "rb") as handle:
        data = handle.read()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and data.endswith(b"IEND\xaeB`\x82")  # the end chunk


def _json(path):
    with open(path, encoding="utf-8") as handle:
        json.load(handle)  # half a file is not JSON


def _surface(path):
    from funcnets.surface import BSplineSurface

    assert BSplineSurface.from_json(os.fspath(path)).size == (4, 4)


def _lines(count, prefix=""):
    def check(path):
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
        assert text.endswith("\n")
        assert sum(line.startswith(prefix) for line in text.splitlines()) == count
    return check


def _step(path):
    with open(path, "rb") as handle:
        assert handle.read().rstrip().endswith(b"END-ISO-10303-21;")


def _html(path):
    with open(path, encoding="utf-8") as handle:
        assert handle.read().rstrip().endswith("</html>")


def _geotiff(path):
    import rasterio

    with rasterio.open(path) as raster:
        assert raster.read(1).shape == (12, 12)


def _rhino(path):
    import rhino3dm

    assert len(rhino3dm.File3dm.Read(os.fspath(path)).Objects) == 1


#: Every output of the commands: (argv with TARGET for the output, output name, check of the complete
#: new file, optional module the command needs); the command runs in the output's folder, where
#: write_inputs puts what it reads.
CLI_WRITERS = {
    "draw": (["draw", "associative", "-o", "TARGET"], "net.png", _png, None),
    "simplify": (["simplify", "associative", "-o", "TARGET"], "simplified.json", _json, None),
    "fit": (["fit", "add.json", "train.csv", "--bases", "poly:2", "-o", "TARGET"], "fitted2.json", _json, None),
    "predict": (["predict", "fitted.json", "train.csv", "-o", "TARGET"], "out.csv", _lines(61), None),
    "fit-surface": (["fit-surface", "points.csv", "--size", "4x4", "-o", "TARGET"], "surface.json",
                    _surface, None),
    "fit-surface-step": (["fit-surface", "points.csv", "--size", "4x4", "-o", "TARGET"], "surface.step",
                         _step, "OCP"),
    "fit-surface-3dm": (["fit-surface", "points.csv", "--size", "4x4", "--3dm", "TARGET"], "surface.3dm",
                        _rhino, "rhino3dm"),
    "fit-surface-obj": (["fit-surface", "points.csv", "--size", "4x4", "--obj", "TARGET"], "mesh.obj",
                        _lines(2 * 63 * 63, "f "), None),
    "fit-surface-plot": (["fit-surface", "points.csv", "--size", "4x4", "--plot", "TARGET"], "surface.png",
                         _png, None),
    "predict-raster": (["predict", "dem.json", "dem.tif", "-o", "TARGET"], "heights.tif", _geotiff, "rasterio"),
    "reproduce-json": (["reproduce", "iglesias2004", "--json", "TARGET"], "tables.json", _json, None),
    "reproduce-html": (["reproduce", "iglesias2004", "--html", "TARGET"], "report.html", _html, None),
    "reproduce-figures": (["reproduce", "iglesias2004", "--figures", "."], "fig1.png", _png, None),
}


def write_inputs(folder, argv):
    """The input files of :data:`CLI_WRITERS` in ``folder``, and those the command ``argv`` reads."""
    import numpy as np

    import funcnets as fn
    from funcnets.cli import main
    from funcnets.files import atomic_write

    s, t = np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8))
    np.savetxt(folder / "points.csv", np.column_stack([s.ravel(), t.ravel(), (s * t).ravel()]),
               delimiter=",", header="x,y,z", comments="")
    fn.models.additive(2).save(folder / "add.json")
    x1, x2 = np.random.default_rng(3).random((2, 60))
    atomic_write(folder / "train.csv",
                 "x_1,x_2,z\n" + "".join(f"{a:.17g},{b:.17g},{a * a + 3 * b:.17g}\n" for a, b in zip(x1, x2)))
    if "fitted.json" in argv:
        assert main(["fit", str(folder / "add.json"), str(folder / "train.csv"), "--bases", "poly:2",
                     "-o", str(folder / "fitted.json")]) == 0
    if "dem.tif" in argv:  # a 12 x 12 DEM of z = row + column (10 m cells) and the surface fitted to it
        import rasterio

        cells = rasterio.Affine(10.0, 0.0, 0.0, 0.0, -10.0, 120.0)
        with rasterio.open(folder / "dem.tif", "w", driver="GTiff", height=12, width=12, count=1,
                           dtype="float32", crs="EPSG:32633", transform=cells) as dem:
            dem.write(np.add.outer(np.arange(12.0), np.arange(12.0)).astype("float32"), 1)
        assert main(["fit-surface", str(folder / "dem.tif"), "--size", "4x4",
                     "-o", str(folder / "dem.json")]) == 0


def run_cli_child(argv, target):
    """Run the funcnets command ``argv`` in a child (cwd: the target's folder), stalled."""
    body = textwrap.dedent(
        """
        import json
        from funcnets.cli import main
        os.chdir(os.path.dirname(sys.argv[1]))
        argv = [sys.argv[1] if a == "TARGET" else a for a in json.loads(sys.argv[2])]
        status = main(argv)
        print("ended with status", status, flush=True)
        """
    )
    return start_child(body, target, json.dumps(argv))


@pytest.mark.parametrize("command", sorted(CLI_WRITERS))
def test_cli_killed_while_writing_keeps_the_previous_output(tmp_path, command):
    argv, name, complete, needs = CLI_WRITERS[command]
    if needs:
        pytest.importorskip(needs)
    write_inputs(tmp_path, argv)
    target = tmp_path / name
    previous = b"the output of an earlier run"
    target.write_bytes(previous)
    before = set(os.listdir(tmp_path))
    second = run_cli_child(argv, target)
    (temporary,) = wait_ready(second)
    complete(temporary)  # the new output was complete, not yet renamed
    assert target.read_bytes() == previous
    kill(second)
    assert target.read_bytes() == previous
    assert_only_target_and_hidden_temporary(tmp_path, name, also=before)


# ------------------------------------------------------------------ in-process faults
def test_a_failed_write_closes_its_own_file_only(tmp_path):
    """When the block raises, atomic_open closes its temporary file, never a descriptor reused since.

    The block closes its handle and opens another file, which gets the freed
    descriptor number: what another thread may do between the handle's close
    and atomic_open's clean-up.  That file must stay open.
    """
    from funcnets.files import atomic_open

    with pytest.raises(RuntimeError, match="interrupted"):
        with atomic_open(tmp_path / "a.txt") as handle:
            number = handle.fileno()
            handle.close()
            other = open(tmp_path / "other.txt", "w", encoding="utf-8")
            assert other.fileno() == number  # the lowest free number: the scenario holds
            raise RuntimeError("interrupted")
    other.write("still open")
    other.close()  # flushes: EBADF if atomic_open closed the number
    assert (tmp_path / "other.txt").read_text(encoding="utf-8") == "still open"
    assert sorted(os.listdir(tmp_path)) == ["other.txt"]

