"""diagrams/runs/run_lock.py and the lock of claim_manifest, with real processes: a second
writer is refused naming the first's pid; the lock of a killed process is taken over."""

import subprocess
import sys
from pathlib import Path

import pytest

import diagrams
from diagrams.runs.manifest import claim_manifest
from diagrams.runs.run_lock import LOCK_FILE, directory_lock

ROOT = Path(diagrams.__file__).parents[1]

# Claims the directory argv[1] for a run (manifest run.json), says so, then waits to be killed.
HOLDER = '''
import sys, time
from pathlib import Path
from diagrams.runs.manifest import claim_manifest
with claim_manifest(Path(sys.argv[1]) / "run.json", {"seed": 0}, "another run"):
    print("claimed", flush=True)
    time.sleep(300)
'''


@pytest.fixture
def holder():
    """``start(directory)``: a process that holds ``directory``'s claim until killed (at the end at the latest)."""
    started = []

    def start(directory: Path) -> subprocess.Popen:
        process = subprocess.Popen([sys.executable, "-c", HOLDER, str(directory)], stdout=subprocess.PIPE, text=True,
                                   cwd=ROOT)
        started.append(process)
        assert process.stdout.readline().strip() == "claimed"
        return process

    yield start
    for process in started:
        process.kill()
        process.wait()


@pytest.mark.timeout(120)
def test_a_second_writer_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over(tmp_path, holder):
    first = holder(tmp_path)
    with pytest.raises(ValueError, match=f"'{tmp_path}' is in use by process {first.pid} "):
        with claim_manifest(tmp_path / "run.json", {"seed": 0}, "another run"):
            pass
    first.kill()  # kill -9: its lock file stays behind, naming a process that is gone
    first.wait()
    assert (tmp_path / LOCK_FILE).read_text().strip() == str(first.pid)
    with claim_manifest(tmp_path / "run.json", {"seed": 0}, "another run"):
        assert (tmp_path / LOCK_FILE).read_text().strip() == str(__import__("os").getpid())
    assert not (tmp_path / LOCK_FILE).exists()  # released: removed


def test_the_lock_is_released_when_the_block_raises(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with directory_lock(tmp_path):
            raise KeyboardInterrupt
    with directory_lock(tmp_path):
        pass
