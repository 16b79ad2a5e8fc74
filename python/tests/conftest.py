"""The dataset the tests read: $PDHUMAN_DATASET if set, else ci-tiny generated once with the pdhuman
binary ($PDHUMAN_BIN, else target/release/pdhuman, else `cargo run --release --`)."""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


# A relative $PDHUMAN_BIN (CI passes target/release/pdhuman) is made absolute once, here, so test
# subprocesses that run in another directory (the dependency-floor venv's pytest) find the same binary.
if os.sep in os.environ.get("PDHUMAN_BIN", ""):
    os.environ["PDHUMAN_BIN"] = os.path.abspath(os.environ["PDHUMAN_BIN"])


def pdhuman_command():
    if os.environ.get("PDHUMAN_BIN"):
        return [os.environ["PDHUMAN_BIN"]]
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    built = target / "release" / "pdhuman"
    if built.is_file():
        return [str(built)]
    if shutil.which("cargo") is None:
        pytest.skip("no pdhuman binary: set PDHUMAN_BIN or PDHUMAN_DATASET, or install cargo")
    return ["cargo", "run", "--quiet", "--release", "--manifest-path", str(REPO / "Cargo.toml"), "--"]


@pytest.fixture(scope="session")
def dataset_dir(tmp_path_factory):
    if os.environ.get("PDHUMAN_DATASET"):
        return Path(os.environ["PDHUMAN_DATASET"])
    out = tmp_path_factory.mktemp("ci-tiny")
    env = dict(os.environ, XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR", "/tmp"))
    cmd = pdhuman_command() + ["generate", "--recipe", str(REPO / "manifests" / "ci-tiny.toml"), "--out", str(out), "--quiet", "--force"]
    subprocess.run(cmd, check=True, env=env)
    return out


@pytest.fixture(scope="session")
def shards_dir(dataset_dir, tmp_path_factory):
    """The dataset's test split as WebDataset shards of 3 samples, from `pdhuman export webdataset`."""
    out = tmp_path_factory.mktemp("wds")
    cmd = pdhuman_command() + ["export", "webdataset", str(dataset_dir), "--out", str(out), "--shard-size", "3", "--split", "test"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return out


def assert_samples_equal(actual, expected):
    """Two sample dicts hold the same keys and values, arrays equal in dtype and every element."""
    assert sorted(actual) == sorted(expected)
    for key, value in expected.items():
        if isinstance(value, dict):
            assert_samples_equal(actual[key], value)
        elif hasattr(value, "dtype"):
            assert actual[key].dtype == value.dtype, key
            np.testing.assert_array_equal(actual[key], value, err_msg=key)
        else:
            assert actual[key] == value, key
