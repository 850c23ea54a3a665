"""Tests of funcnets.files: atomic writes and the point readers.

Oracles: the bytes on disk (read back with plain ``open``), ``numpy.loadtxt``
and ``numpy.save`` for the parsers, and monkeypatched failures of ``os.replace``
and ``os.fsync`` for the cleanup paths.
"""

import io
import os
import stat
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from funcnets.errors import DataError, FileFormatError, ParameterError
from funcnets.files import POINT_FORMATS, atomic_open, atomic_write, read_points


def write_bytes(path, data):
    with open(path, "wb") as handle:
        handle.write(data)
    return str(path)


def write_text(path, text):
    return write_bytes(path, text.encode("utf-8"))


# ------------------------------------------------------------ atomic_write


class TestAtomicWrite:
    def test_text_is_written_as_exact_utf8(self, tmp_path):
        text = "x,y\r\nλ = 1\n∂f/∂s\n"
        atomic_write(tmp_path / "a.txt", text)
        assert (tmp_path / "a.txt").read_bytes() == text.encode("utf-8")

    def test_bytes_are_written_exactly(self, tmp_path):
        data = bytes(range(256)) * 3
        atomic_write(tmp_path / "a.bin", data)
        assert (tmp_path / "a.bin").read_bytes() == data
        atomic_write(tmp_path / "b.bin", bytearray(b"\x00\x01"))
        assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"

    def test_replaces_previous_content_and_leaves_no_temporary(self, tmp_path):
        path = tmp_path / "net.json"
        atomic_write(path, "first, a longer content")
        atomic_write(path, "second")
        assert path.read_text(encoding="utf-8") == "second"
        assert os.listdir(tmp_path) == ["net.json"]

    def test_keeps_the_permissions_of_the_replaced_file(self, tmp_path):
        path = tmp_path / "script.sh"
        atomic_write(path, "#!/bin/sh\n")
        os.chmod(path, 0o750)
        atomic_write(path, "#!/bin/sh\necho\n")
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o750

    def test_new_file_gets_the_mode_open_would_give(self, tmp_path):
        atomic_write(tmp_path / "new.txt", "x")
        with open(tmp_path / "plain.txt", "w") as handle:
            handle.write("x")
        assert stat.S_IMODE(os.stat(tmp_path / "new.txt").st_mode) == stat.S_IMODE(
            os.stat(tmp_path / "plain.txt").st_mode
        )

    @pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
    @pytest.mark.parametrize("umask", [0o022, 0o077, 0o002, 0o000])
    def test_new_file_follows_the_umask_in_force_when_it_is_written(self, tmp_path, umask):
        previous = os.umask(umask)  # set after funcnets.files was imported
        try:
            atomic_write(tmp_path / "new.txt", "x")
        finally:
            os.umask(previous)
        assert stat.S_IMODE(os.stat(tmp_path / "new.txt").st_mode) == 0o666 & ~umask

    @pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
    @pytest.mark.parametrize("existing", [None, 0o600, 0o640, 0o755])
    def test_the_temporary_file_is_never_wider_than_the_target(self, tmp_path, monkeypatch, existing):
        path = tmp_path / "secret.txt"
        if existing is not None:
            path.write_text("old")
            os.chmod(path, existing)
        seen = []
        real_replace = os.replace

        def replace(source, destination):
            seen.append(stat.S_IMODE(os.stat(source).st_mode))
            return real_replace(source, destination)

        monkeypatch.setattr(os, "replace", replace)
        previous = os.umask(0)  # the widest umask: only the requested mode limits the file
        try:
            with atomic_open(path) as handle:
                temporary = [e for e in os.listdir(tmp_path) if e.endswith(".tmp")]
                seen.append(stat.S_IMODE(os.stat(tmp_path / temporary[0]).st_mode))
                handle.write("new")
        finally:
            os.umask(previous)
        expected = 0o666 if existing is None else existing
        assert seen == [expected, expected]
        assert stat.S_IMODE(os.stat(path).st_mode) == expected
        assert path.read_text() == "new"

    def test_importing_and_writing_never_change_the_umask(self, tmp_path):
        code = textwrap.dedent(
            """
            import os, sys
            calls = []
            real = os.umask
            os.umask = lambda mask: calls.append(mask) or real(mask)
            from funcnets.files import atomic_write
            atomic_write(os.path.join(sys.argv[1], "a.txt"), "x")
            atomic_write(os.path.join(sys.argv[1], "a.txt"), "y")
            print(calls)
            """
        )
        done = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == "[]"
        assert (tmp_path / "a.txt").read_text() == "y"

    def test_writes_through_a_symbolic_link(self, tmp_path):
        real = tmp_path / "real.txt"
        atomic_write(real, "old")
        link = tmp_path / "link.txt"
        os.symlink(real, link)
        atomic_write(link, "new")
        assert link.is_symlink()
        assert real.read_text() == "new"

    def test_writes_through_a_special_file_and_never_replaces_it(self, tmp_path):
        """A FIFO (as /dev/null, a device) is written into, not renamed over (QA: `-o /dev/null`
        as root replaced the device with a regular file)."""
        import stat
        import threading

        fifo = tmp_path / "pipe"
        os.mkfifo(fifo)
        received = []
        reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
        reader.start()
        atomic_write(fifo, "through")
        reader.join(timeout=10)
        assert received == [b"through"]
        assert stat.S_ISFIFO(os.stat(fifo).st_mode)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]  # no temporary left
        atomic_write(os.devnull, "discarded")
        assert stat.S_ISCHR(os.stat(os.devnull).st_mode)

    def test_missing_directory_raises_oserror_naming_the_target(self, tmp_path):
        target = tmp_path / "missing" / "a.txt"
        with pytest.raises(FileNotFoundError) as info:
            atomic_write(target, "x")
        assert info.value.filename == str(target)
        assert str(target) in str(info.value) and ".tmp" not in str(info.value)
        assert os.listdir(tmp_path) == []

    @pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True,
                        reason="root may write into read-only folders")
    def test_read_only_directory_raises_permission_error(self, tmp_path):
        folder = tmp_path / "ro"
        folder.mkdir()
        os.chmod(folder, 0o500)
        try:
            with pytest.raises(PermissionError, match="a.txt"):
                atomic_write(folder / "a.txt", "x")
        finally:
            os.chmod(folder, 0o700)

    @pytest.mark.parametrize("data", [None, 3, ["a"], {"a": 1}])
    def test_rejects_data_that_is_neither_text_nor_bytes(self, tmp_path, data):
        with pytest.raises(ParameterError, match="The 'data' parameter of atomic_write must be a str or bytes. Got"):
            atomic_write(tmp_path / "a.txt", data)
        assert os.listdir(tmp_path) == []

    @pytest.mark.parametrize("failing", ["replace", "fsync"])
    def test_failure_before_the_rename_keeps_the_target(self, tmp_path, monkeypatch, failing):
        path = tmp_path / "surface.json"
        atomic_write(path, "previous")

        def broken(*args, **kwargs):
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(os, failing, broken)
        with pytest.raises(OSError, match="No space left"):
            atomic_write(path, "next, never complete")
        monkeypatch.undo()
        assert path.read_text() == "previous"
        assert os.listdir(tmp_path) == ["surface.json"]


class TestAtomicOpen:
    @pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
    def test_exception_in_the_block_keeps_the_target(self, tmp_path, error):
        path = tmp_path / "table.txt"
        atomic_write(path, "previous")
        with pytest.raises(type(error)):
            with atomic_open(path) as handle:
                handle.write("partial")
                raise error
        assert path.read_text() == "previous"
        assert os.listdir(tmp_path) == ["table.txt"]

    def test_exception_in_the_block_creates_no_target(self, tmp_path):
        with pytest.raises(ValueError):
            with atomic_open(tmp_path / "new.txt") as handle:
                handle.write("partial")
                raise ValueError
        assert os.listdir(tmp_path) == []

    def test_target_is_untouched_until_the_block_ends(self, tmp_path):
        path = tmp_path / "out.txt"
        atomic_write(path, "previous")
        with atomic_open(path) as handle:
            handle.write("next")
            handle.flush()
            assert path.read_text() == "previous"
        assert path.read_text() == "next"

    def test_text_mode_does_not_translate_newlines(self, tmp_path):
        with atomic_open(tmp_path / "a.txt", "w") as handle:
            handle.write("a\r\nb\n")
        assert (tmp_path / "a.txt").read_bytes() == b"a\r\nb\n"

    def test_binary_mode_with_numpy_save(self, tmp_path):
        array = np.random.default_rng(0).normal(size=(5, 3))
        with atomic_open(tmp_path / "a.npy", "wb") as handle:
            np.save(handle, array)
        np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), array)

    def test_binary_mode_with_matplotlib_savefig(self, tmp_path):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots()
        axes.plot([0, 1], [1, 0])
        with atomic_open(tmp_path / "a.png", "wb") as handle:
            figure.savefig(handle, format="png")
        plt.close(figure)
        assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    def test_rejects_other_modes(self, tmp_path):
        with pytest.raises(ParameterError, match="The 'mode' parameter of atomic_open must be one of 'w', 'wt', 'wb'. Got 'a' instead."):
            with atomic_open(tmp_path / "a.txt", "a"):
                pass
        assert os.listdir(tmp_path) == []


# ------------------------------------------------------------ read_points


class TestReadDelimited:
    def test_matches_numpy_loadtxt_on_a_csv_with_header(self, tmp_path):
        rng = np.random.default_rng(1)
        points = rng.normal(size=(40, 3))
        path = tmp_path / "p.csv"
        np.savetxt(path, points, delimiter=",", header="x,y,z", comments="")
        expected = np.loadtxt(path, delimiter=",", skiprows=1)
        np.testing.assert_array_equal(read_points(path), expected)

    def test_round_trip_with_17_digits_is_exact(self, tmp_path):
        points = np.random.default_rng(2).normal(size=(30, 3)) * 1e5
        path = tmp_path / "p.txt"
        np.savetxt(path, points, fmt="%.17g")
        np.testing.assert_array_equal(read_points(path), points)

    @pytest.mark.parametrize(
        "text",
        [
            "0 0 1\n1 0 2\n2 1 3\n",
            "0,0,1\n1,0,2\n2,1,3\n",
            "0;0;1\n1;0;2\n2;1;3\n",
            "0\t0\t1\n  1   0  2\n2 1 3",
            "0 , 0 , 1\n1, 0,2\n2 ;1; 3\n",
            "x y z\n0 0 1\n1 0 2\n2 1 3\n",
            '"x","y","z"\n"0","0","1"\n1,0,2\n2,1,3\n',
            "# scan 7\n\n0 0 1  # first\n\n1 0 2\n# gap\n2 1 3\n",
            "\ufeffx;y;z\r\n0;0;1\r\n1;0;2\r\n2;1;3\r\n",
            "0e0 0.0 1.\n1 -0 2E0\n+2 1 3\n",
        ],
        ids=["spaces", "commas", "semicolons", "tabs", "padded", "header", "quoted",
             "comments", "bom-crlf", "float-syntax"],
    )
    def test_separators_headers_and_comments(self, tmp_path, text):
        path = write_text(tmp_path / "p.csv", text)
        np.testing.assert_array_equal(
            read_points(path), [[0.0, 0.0, 1.0], [1.0, 0.0, 2.0], [2.0, 1.0, 3.0]]
        )

    def test_one_column_gives_a_column_array(self, tmp_path):
        path = write_text(tmp_path / "p.txt", "1\n2\n3\n")
        assert read_points(path).shape == (3, 1)

    def test_returns_float64(self, tmp_path):
        path = write_text(tmp_path / "p.txt", "1 2\n3 4\n")
        assert read_points(path).dtype == np.float64

    @pytest.mark.parametrize(
        "text, fragment",
        [
            ("0 0 1\n1 0\n", "p.csv, line 2: expected 3 columns (as on line 1), got 2: '1 0'"),
            ("x,y,z\n0,0,1\n\n# c\n1,0,2,5\n", "p.csv, line 5: expected 3 columns (as on line 2), got 4"),
            ("0 0 1\n1 0 abc\n", "p.csv, line 2: 'abc' is not a number"),
            ("0 0 1\n1 0 1.2.3\n", "p.csv, line 2: '1.2.3' is not a number"),
            ("x y z\n0 0 1\nu v w\n", "p.csv, line 3: 'u' is not a number"),
            ("0 0 1\n1 0 nan\n", "p.csv, line 2: 'nan' is not finite"),
            ("0 0 1\n1 -inf 2\n", "p.csv, line 2: '-inf' is not finite"),
            ("0 0 1\n1 0 1e999\n", "p.csv, line 2: '1e999' is not finite"),
            ("0,0,1\n1,,2\n", "p.csv, line 2: empty field in '1,,2'"),
            ("0,0,1,\n", "p.csv, line 1: empty field"),
            ("", "p.csv holds no points"),
            ("\n\n  \n", "p.csv holds no points"),
            ("# only a comment\n", "p.csv holds no points"),
            ("x,y,z\n", "p.csv holds no points"),
        ],
    )
    def test_malformed_rows_name_the_file_and_line(self, tmp_path, text, fragment):
        path = write_text(tmp_path / "p.csv", text)
        with pytest.raises(FileFormatError) as info:
            read_points(path)
        assert fragment in str(info.value)
        assert str(path) in str(info.value)

    def test_long_lines_are_shortened_in_the_message(self, tmp_path):
        path = write_text(tmp_path / "p.csv", "0 0 1\n" + " ".join(["1"] * 200) + "\n")
        with pytest.raises(FileFormatError, match="line 2: expected 3 columns") as info:
            read_points(path)
        assert len(str(info.value)) < 250

    def test_binary_garbage_is_a_file_format_error(self, tmp_path):
        path = write_bytes(tmp_path / "p.csv", b"0 0 1\n\xff\xfe\x00\x81garbage")
        with pytest.raises(FileFormatError, match=r"line 2: the file is not UTF-8 text"):
            read_points(path)

    def test_nul_bytes_are_refused(self, tmp_path):
        path = write_bytes(tmp_path / "p.csv", b"0 0 1\n0 \x00 1\n")
        with pytest.raises(FileFormatError, match="line 2: NUL byte"):
            read_points(path)

    def test_npy_content_under_a_csv_name_says_so(self, tmp_path):
        buffer = io.BytesIO()
        np.save(buffer, np.zeros((2, 3)))
        path = write_bytes(tmp_path / "p.csv", buffer.getvalue())
        with pytest.raises(FileFormatError, match="is a NumPy .npy file; give it the .npy extension"):
            read_points(path)


class TestFastPathRegressions:
    """Cases where numpy's fast path once disagreed with the careful reader (found by hypothesis)."""

    def test_a_name_line_in_xyz_is_not_a_header(self, tmp_path):
        path = write_bytes(tmp_path / "p.xyz", b";\r0")
        with pytest.raises(FileFormatError, match="line 1: ';' is not a number"):
            read_points(path)

    def test_a_separator_before_a_comment_is_an_empty_field(self, tmp_path):
        path = write_text(tmp_path / "p.csv", "0,# comment\n")
        with pytest.raises(FileFormatError, match="line 1: empty field in '0,# comment'"):
            read_points(path)

    @pytest.mark.parametrize("text", ["1,2\n3;4\n", "1,2\n3 4\n", "1 ,2\n3, 4\n"])
    def test_mixed_separators_give_the_careful_result(self, tmp_path, text):
        path = write_text(tmp_path / "p.csv", text)
        np.testing.assert_array_equal(read_points(path), [[1, 2], [3, 4]])


class TestReadXYZ:
    def test_count_and_title_lines(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "3\nframe 3 of a scan\n0 0 1\n1 0 2\n2 1 3\n")
        np.testing.assert_array_equal(read_points(path, dim=3), [[0, 0, 1], [1, 0, 2], [2, 1, 3]])

    def test_count_without_title(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "2\n0 0 1\n1 0 2\n")
        np.testing.assert_array_equal(read_points(path), [[0, 0, 1], [1, 0, 2]])

    def test_plain_columns(self, tmp_path):
        points = np.random.default_rng(3).uniform(size=(20, 3))
        path = tmp_path / "p.xyz"
        np.savetxt(path, points, fmt="%.17g")
        np.testing.assert_array_equal(read_points(path), points)

    def test_count_mismatch_says_the_file_may_be_truncated(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "5\ntitle\n0 0 1\n1 0 2\n")
        with pytest.raises(FileFormatError, match="line 1: the file declares 5 points but holds 2. The file may be truncated"):
            read_points(path)

    def test_count_with_no_points(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "4\n")
        with pytest.raises(FileFormatError, match="p.xyz holds no points"):
            read_points(path)

    def test_bad_row_has_its_physical_line_number(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "3\ntitle\n0 0 1\n1 0\n2 1 3\n")
        with pytest.raises(FileFormatError, match="p.xyz, line 4: expected 3 columns"):
            read_points(path)

    def test_commas_are_not_separators_in_xyz(self, tmp_path):
        path = write_text(tmp_path / "p.xyz", "0,0,1\n")
        with pytest.raises(FileFormatError, match="line 1: '0,0,1' is not a number"):
            read_points(path)


class TestReadNpy:
    def npy(self, tmp_path, array, name="p.npy"):
        path = tmp_path / name
        np.save(path, array)
        return path

    @pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64])
    def test_round_trip(self, tmp_path, dtype):
        array = (np.random.default_rng(4).normal(size=(9, 3)) * 10).astype(dtype)
        result = read_points(self.npy(tmp_path, array))
        assert result.dtype == np.float64
        np.testing.assert_array_equal(result, array.astype(np.float64))

    @pytest.mark.parametrize("shape", [(5,), (2, 3, 4), ()])
    def test_wrong_dimensions_are_data_errors(self, tmp_path, shape):
        with pytest.raises(DataError, match=r"holds an array of shape .*points must be 2-D, \(n, d\)"):
            read_points(self.npy(tmp_path, np.zeros(shape)))

    def test_complex_is_a_data_error(self, tmp_path):
        with pytest.raises(DataError, match="dtype complex128; real numbers are needed"):
            read_points(self.npy(tmp_path, np.zeros((2, 3), dtype=complex)))

    def test_pickled_objects_are_refused(self, tmp_path):
        path = tmp_path / "p.npy"
        np.save(path, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        with pytest.raises(FileFormatError, match="is not a readable .npy file"):
            read_points(path)

    def test_truncated_file(self, tmp_path):
        path = self.npy(tmp_path, np.zeros((100, 3)))
        data = path.read_bytes()
        write_bytes(path, data[: len(data) // 2])
        with pytest.raises(FileFormatError, match="is not a readable .npy file .*It may be truncated"):
            read_points(path)

    def test_text_under_an_npy_name(self, tmp_path):
        path = write_text(tmp_path / "p.npy", "0 0 1\n")
        with pytest.raises(FileFormatError, match=r"p.npy is not a NumPy .npy file \(no .npy header\)"):
            read_points(path)

    def test_non_finite_names_the_row(self, tmp_path):
        array = np.zeros((4, 3))
        array[2, 1] = np.inf
        with pytest.raises(FileFormatError, match="row 2: column 1 is inf; all coordinates must be finite"):
            read_points(self.npy(tmp_path, array))

    def test_empty_array(self, tmp_path):
        with pytest.raises(FileFormatError, match=r"holds no points \(shape \(0, 3\)\)"):
            read_points(self.npy(tmp_path, np.zeros((0, 3))))


class TestReadPointsCommon:
    def test_every_format_is_registered_with_a_dotted_lowercase_extension(self):
        assert set(POINT_FORMATS) == {".csv", ".txt", ".xyz", ".npy", ".ply", ".las", ".laz", ".tif", ".tiff"}

    # PLY and LAS/LAZ (written by plyfile and laspy; LAS rounds to its scale): test_pointcloud_files.py
    @pytest.mark.parametrize("extension", [".csv", ".npy", ".txt", ".xyz"])
    def test_every_format_reads_the_same_points(self, tmp_path, extension):
        points = np.random.default_rng(5).normal(size=(7, 3))
        path = tmp_path / f"p{extension}"
        if extension == ".npy":
            np.save(path, points)
        else:
            np.savetxt(path, points, fmt="%.17g")
        np.testing.assert_array_equal(read_points(path), points)

    def test_extension_is_case_insensitive(self, tmp_path):
        path = write_text(tmp_path / "P.CSV", "1,2,3\n")
        assert read_points(path).shape == (1, 3)

    def test_unknown_extension_lists_the_known_ones(self, tmp_path):
        path = write_text(tmp_path / "p.dat", "1 2 3\n")
        with pytest.raises(FileFormatError, match=r"unknown extension '.dat'. Use one of .csv, .las, .laz, .npy, .ply, .tif, .tiff, .txt, .xyz"):
            read_points(path)

    def test_missing_file_is_a_file_format_error(self, tmp_path):
        with pytest.raises(FileFormatError, match=r"Cannot read points from .*nothere.csv: No such file"):
            read_points(tmp_path / "nothere.csv")

    def test_directory_is_a_file_format_error(self, tmp_path):
        os.mkdir(tmp_path / "folder.csv")
        with pytest.raises(FileFormatError, match="Cannot read points from"):
            read_points(tmp_path / "folder.csv")

    def test_dim_mismatch_is_a_data_error(self, tmp_path):
        path = write_text(tmp_path / "p.csv", "1,2\n3,4\n")
        with pytest.raises(DataError, match=r"p.csv has 2 columns per point; 3 are needed. Got points of shape \(2, 2\)"):
            read_points(path, dim=3)
