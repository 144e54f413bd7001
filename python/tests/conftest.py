"""Shared fixtures: the data directory (skipped without it, a failure under CI=true, as the C
tests), the dfm program, a private operator cache."""
import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session", autouse=True)
def private_cache(tmp_path_factory):
    os.environ["DFM_CACHE"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session")
def faust():
    d = os.environ.get("DFM_DATA") or os.environ.get("DFM_DATA_DEFAULT") or str(ROOT.parent / "shared" / "data")
    f = pathlib.Path(d) / "FAUST_r"
    if not (f / "off" / "tr_reg_080.off").is_file():
        if os.environ.get("CI") == "true":
            pytest.fail(f"FAUST_r missing under {d} (CI=true: failure)")
        pytest.skip(f"FAUST_r missing under {d}")
    return f


@pytest.fixture(scope="session")
def dfm_bin():
    b = os.environ.get("DFM_BIN")
    if not b:
        pytest.skip("DFM_BIN is not set (the dfm program, for the comparisons with the command line)")
    return b


@pytest.fixture(scope="session")
def checkpoint():
    return ROOT / "checkpoints" / "faust_r_unsupervised.safetensors"
