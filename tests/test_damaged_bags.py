"""scripts/inspect_bag.py on damaged, unfinished, empty and wrong inputs: one line, a non-zero exit, never a
traceback; recover salvages what there is into a new sibling bag and says so when there is nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_bags import TOPICS, write_bag

from infante_bag.bag_writer import BagWriter, qos_profile

REPO = Path(__file__).resolve().parent.parent
SCRIPT = str(REPO / "scripts" / "inspect_bag.py")


def inspect(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True, text=True, timeout=120,
                          cwd=cwd)


def one_line_error(done: subprocess.CompletedProcess, status: int, *needles: str) -> None:
    assert done.returncode == status, (done.returncode, done.stdout, done.stderr)
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout
    lines = [line for line in done.stderr.strip().splitlines() if not line.startswith("warning:")]
    assert len(lines) == 1, done.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture
def good(tmp_path) -> Path:
    write_bag(tmp_path / "good", n=300)
    return tmp_path / "good"


def _truncated(good: Path, tmp_path: Path, keep) -> Path:
    data = (good / "good_0.mcap").read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:keep(len(data))])
    return path


@pytest.mark.parametrize("command", ["info", "metrics", "export", "diff"])
def test_a_file_truncated_at_half_says_unfinished_and_names_recover(good, tmp_path, command):
    path = _truncated(good, tmp_path, lambda n: n // 2)
    extra = {"export": ["--csv", tmp_path / "csv"], "diff": [good]}.get(command, [])
    one_line_error(inspect(command, path, *extra), 2, "unfinished", "recover", str(path))
    if command == "diff":  # either side
        one_line_error(inspect("diff", good, path), 2, "unfinished", "recover", str(path))
    assert not (tmp_path / "csv").exists()  # nothing half-written


def test_a_file_cut_to_ten_bytes(good, tmp_path):
    one_line_error(inspect("info", _truncated(good, tmp_path, lambda n: 10)), 2, "unfinished")
    one_line_error(inspect("diff", good, _truncated(good, tmp_path, lambda n: 10)), 2, "unfinished")


@pytest.mark.parametrize("command", ["info", "diff"])
def test_a_cut_file_with_a_footer_glued_on_says_damaged_the_same_way_in_every_command(good, tmp_path, command):
    data = (good / "good_0.mcap").read_bytes()
    path = tmp_path / "glued.mcap"
    path.write_bytes(data[: len(data) // 2] + data[-8:])  # the magic at both ends, the middle gone
    one_line_error(inspect(command, path, *([good] if command == "diff" else [])), 2, "is damaged", "recover",
                   str(path))


def test_garbage_is_not_an_mcap_file(tmp_path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(bytes(range(256)) * 40)
    one_line_error(inspect("info", path), 2, "not an MCAP file")


def test_an_empty_file(tmp_path):
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    one_line_error(inspect("metrics", path), 2, "is empty")


def test_a_directory_that_is_not_a_bag(tmp_path):
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "readme.txt").write_text("hello")
    one_line_error(inspect("info", tmp_path / "notabag"), 2, "neither an .mcap file nor a bag directory")


def test_a_path_that_does_not_exist(tmp_path):
    one_line_error(inspect("plot", tmp_path / "nowhere"), 2, "does not exist")


@pytest.mark.parametrize("metadata", [b"\xff\xfe garbage \x00\x01", b"rosbag2_bagfile_information: [1, 2\n",
                                      b"just a string\n", b"rosbag2_bagfile_information: {relative_file_paths: []}\n",
                                      b"rosbag2_bagfile_information: {relative_file_paths: good_0.mcap}\n",
                                      b"rosbag2_bagfile_information: {relative_file_paths: [7]}\n"])
def test_an_unreadable_metadata_yaml_falls_back_to_the_mcap_with_a_warning(good, metadata):
    (good / "metadata.yaml").write_bytes(metadata)
    done = inspect("info", good)
    assert done.returncode == 0, done.stderr
    assert "warning:" in done.stderr and "metadata.yaml" in done.stderr and "Traceback" not in done.stderr
    warnings = [line for line in done.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1, warnings  # said once
    if b"relative_file_paths: good" in metadata or b"[7]" in metadata:  # a string is not indexed as a list
        assert "relative_file_paths must be a list of file names" in done.stderr, done.stderr
    assert "/infante/odometry" in done.stdout


def test_an_empty_bag_says_so(tmp_path):
    writer = BagWriter(tmp_path / "empty")
    writer.add_topic("/clock", TOPICS["/clock"], [qos_profile("best_effort", depth=1)])
    writer.close()
    info = inspect("info", tmp_path / "empty")
    assert info.returncode == 0 and "no messages" in info.stdout
    one_line_error(inspect("metrics", tmp_path / "empty"), 1, "no messages")
    one_line_error(inspect("plot", tmp_path / "empty"), 1, "no messages")


def test_a_killed_recorder_bag_says_unfinished_and_recover_salvages_it_into_a_sibling(tmp_path):
    writer = write_bag(tmp_path / "killed", n=300, close=False, flush_period_s=0.0)
    writer._stream.flush()  # what a kill -9 leaves: flushed chunks, no summary, no footer
    one_line_error(inspect("info", tmp_path / "killed"), 2, "unfinished", "recover")
    done = inspect("recover", tmp_path / "killed")  # a bag directory, no --out
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "killed_recovered" / "metadata.yaml").is_file()
    assert sorted(p.name for p in (tmp_path / "killed").iterdir()) == ["killed_0.mcap"]  # the input untouched
    assert inspect("info", tmp_path / "killed_recovered").returncode == 0


def test_recover_on_garbage_salvages_nothing_and_leaves_nothing(tmp_path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(b"\x00" * 1000)
    one_line_error(inspect("recover", path, "--out", tmp_path / "out"), 1, "nothing salvaged")
    assert not (tmp_path / "out").exists()


def test_recover_a_relative_file_without_out_and_never_over_an_existing_bag(good, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(good / "good_0.mcap", work / "x.mcap")
    done = inspect("recover", "x.mcap", cwd=work)  # a loose file: the new bag goes beside it
    assert done.returncode == 0, done.stderr
    assert (work / "x_recovered" / "metadata.yaml").is_file()
    one_line_error(inspect("recover", "x.mcap", cwd=work), 2, "already exists")
    one_line_error(inspect("recover", good, "--out", good / "inside"), 2, "inside the input")


def test_plot_writes_into_the_working_directory_by_default(good, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    done = inspect("plot", good, cwd=work)
    assert done.returncode == 0, done.stderr
    assert (work / "good_plots").is_dir() and not (good.parent / "good_plots").exists()
