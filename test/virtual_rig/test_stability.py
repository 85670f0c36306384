"""The rig refuses a time step DEM cannot integrate, unless the material is softened
explicitly, and says what would be stable.
"""

from __future__ import annotations

import pytest
from rig_configs import study_rig

from pipe_conveyor_monitor.virtual_rig.config import rig_config_from
from pipe_conveyor_monitor.virtual_rig.errors import UnstableTimeStepError
from pipe_conveyor_monitor.virtual_rig.stability import (
    STABLE_SHARE,
    check_time_step,
    rayleigh_time_step,
)

pytestmark = pytest.mark.unit


def test_the_rayleigh_step_of_a_10_mm_coal_sphere_is_about_13_microseconds() -> None:
    config = rig_config_from(study_rig())
    assert rayleigh_time_step(0.005, 1200.0, config.material) == pytest.approx(1.326e-5, rel=1e-3)


def test_the_studys_own_step_at_its_own_stiffness_is_refused_with_the_way_out() -> None:
    document = study_rig()
    del document["stiffness_scaling"]
    with pytest.raises(UnstableTimeStepError) as refusal:
        check_time_step(rig_config_from(document))
    message = str(refusal.value)
    # the smallest sphere of the sweep: 10 mm - 5 %
    assert "time.step 0.0003 s is 23.8 x the Rayleigh critical step 1.26e-05 s" in message
    assert "of a 9.5 mm sphere at shear modulus 1.98e+09 Pa" in message
    assert "a stable step is at most 3.78e-06 s" in message
    assert "stiffness_scaling.shear_modulus" in message


def test_softened_coal_makes_the_studys_step_stable() -> None:
    check = check_time_step(rig_config_from(study_rig()))
    assert check.share == pytest.approx(0.24, abs=0.01)
    assert check.share <= STABLE_SHARE


def test_a_softening_that_is_not_enough_is_refused_too() -> None:
    document = study_rig()
    document["stiffness_scaling"] = {"shear_modulus": 2.0e7}
    with pytest.raises(UnstableTimeStepError, match="or soften it further"):
        check_time_step(rig_config_from(document))
