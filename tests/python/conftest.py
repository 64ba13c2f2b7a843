"""Fixtures shared by the FMU peers (test_fmu.py, test_fmu_moving.py).

The FMU is at $RESCUE_FMU (default target/fmu/RescueBoat.fmu, made by
`cargo run --release -p rescue-fmu --bin package-fmu`).
"""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FMU = Path(os.environ.get("RESCUE_FMU", ROOT / "target" / "fmu" / "RescueBoat.fmu"))


@pytest.fixture(scope="module")
def md():
    """The FMU's model description, as fmpy reads it."""
    from fmpy import read_model_description

    assert FMU.is_file(), f"{FMU} missing: run cargo run --release -p rescue-fmu --bin package-fmu"
    return read_model_description(str(FMU))


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory):
    """The FMU unpacked once per test module."""
    from fmpy import extract

    return extract(str(FMU), unzipdir=str(tmp_path_factory.mktemp("fmu")))


@pytest.fixture(scope="module")
def vrs(md):
    """Value reference by variable name."""
    return {v.name: v.valueReference for v in md.modelVariables}
