"""The runtime dependency floors of pyproject.toml are enough: a fresh virtual environment with exactly
those versions (and the test tools at their newest) passes the reader's other tests."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

PYTHON_DIR = Path(__file__).resolve().parents[1]


def floor_pins():
    """``name==floor`` for every runtime dependency, each of which must state a floor ``>=``."""
    tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11's tomllib")
    with open(PYTHON_DIR / "pyproject.toml", "rb") as f:
        dependencies = tomllib.load(f)["project"]["dependencies"]
    pins = []
    for dependency in dependencies:
        match = re.fullmatch(r"([A-Za-z0-9_.-]+)>=([0-9][0-9A-Za-z.]*)", dependency)
        assert match, f"pyproject.toml: expected every dependency as name>=floor, found {dependency!r}"
        pins.append(f"{match[1]}=={match[2]}")
    return pins


def run(cmd, **kwargs):
    result = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    assert result.returncode == 0, f"{' '.join(cmd)} exited {result.returncode}:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
    return result.stdout


def test_reader_tests_pass_on_the_floor_versions(dataset_dir, tmp_path):
    pins = floor_pins()
    venv = tmp_path / "floors"
    run([sys.executable, "-m", "venv", str(venv)])
    python = str(venv / "bin" / "python")
    run([python, "-m", "pip", "install", "-q", "--only-binary", ":all:", *pins, "pytest", "Pillow", "webdataset"])
    installed = run([python, "-m", "pip", "freeze"]).lower().replace("_", "-").split()
    for pin in pins:
        assert pin.lower().replace("_", "-") in installed, f"{pin} not installed as asked: {installed}"
    # The package from the source tree, on the pinned dependencies; the dataset is the session's.
    env = dict(os.environ, PYTHONPATH=str(PYTHON_DIR), PDHUMAN_DATASET=str(dataset_dir))
    tests = PYTHON_DIR / "tests"
    summary = run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tests), f"--ignore={tests / Path(__file__).name}"], env=env, cwd=tmp_path)
    assert " passed" in summary, summary
