"""PX4 parameters: names, defaults, QGroundControl .params files and their errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.px4 import PX4_VERSION
from cacda_bench.px4.params import PARAM_DEFS, Px4Params, read_params_file


def test_v114_defaults() -> None:
    p = Px4Params()
    assert PX4_VERSION == "v1.14"
    assert p["MC_ROLL_P"] == 6.5 and p["MC_PITCH_P"] == 6.5  # 4.0 only after 2025-06
    assert p["MPC_XY_VEL_P_ACC"] == 1.8 and p["MPC_Z_VEL_P_ACC"] == 4.0
    assert p["COM_OF_LOSS_T"] == 1.0
    assert p["MPC_TILTMAX_AIR"] == 45.0
    assert len({d.name for d in PARAM_DEFS}) == len(PARAM_DEFS)


def test_params_file_overrides(tmp_path: Path) -> None:
    f = tmp_path / "x.params"
    f.write_text("# Onboard parameters\n#\n1\t1\tMC_ROLL_P\t4.000000\t9\n1 1 MPC_USE_HTE 0 6\n")
    p = Px4Params().merged_with_file(f)
    assert p["MC_ROLL_P"] == 4.0 and p["MPC_USE_HTE"] == 0.0
    assert p["MC_PITCH_P"] == 6.5


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("1\t1\tMC_ROLL_PP\t4.0\t9", "unknown PX4 parameter 'MC_ROLL_PP'"),
        ("1\t1\tMC_ROLL_P\tfast\t9", "value 'fast' is not a number"),
        ("1\t1\tMC_ROLL_P\t40\t9", "outside"),
        ("1\t1\tMC_ROLL_P\tnan\t9", "not finite"),
        ("1\t1\tMC_ROLL_P\t4.0", "expected 5 fields"),
        ("1\t1\tMPC_USE_HTE\t0.5\t9", "integer parameter"),
        ("1\t1\tMC_ROLL_P\t4.0\t99", "not a MAV_PARAM_TYPE"),
        ("1\t1\tMC_AIRMODE\t1\t6", "only airmode disabled"),
    ],
)
def test_bad_params_file_names_file_and_line(tmp_path: Path, line: str, message: str) -> None:
    f = tmp_path / "bad.params"
    f.write_text("# header\n1\t1\tMC_YAW_P\t2.8\t9\n" + line + "\n")
    with pytest.raises(UserInputError) as exc:
        read_params_file(f)
    assert f"{f}:3:" in str(exc.value)
    assert message in str(exc.value)


def test_missing_params_file(tmp_path: Path) -> None:
    with pytest.raises(UserInputError, match="cannot read parameter file"):
        read_params_file(tmp_path / "nope.params")
