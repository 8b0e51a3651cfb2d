"""Propeller load torque T_l = C_q omega^2 with the reference's coefficient."""

import numpy as np
import pytest

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes import physical
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import propeller as prop


def test_load_coefficient_matches_the_reference_powertrain():
    from progpy.models import ESC, DCMotor, Powertrain

    reference = Powertrain(ESC(), DCMotor())
    np.testing.assert_allclose(prop.PropellerParams().C_q, reference.parameters["C_q"], rtol=1e-14)
    np.testing.assert_allclose(prop.PropellerParams().C_q, 5.42e-7 * 1.225 * 0.381**5)


def test_load_torque_grows_with_the_square_of_speed_and_opposes_rotation():
    p = prop.PropellerParams()
    np.testing.assert_allclose(prop.load_torque(p, 300.0), p.C_q * 300.0**2)
    np.testing.assert_allclose(prop.load_torque(p, 600.0), 4 * prop.load_torque(p, 300.0))
    np.testing.assert_allclose(prop.load_torque(p, -300.0), -prop.load_torque(p, 300.0))


def test_validate_rejects_impossible_values():
    with pytest.raises(InputError, match="D must be positive"):
        physical.check(prop.PropellerParams(D=0.0), "p.yaml")
    with pytest.raises(InputError, match="c_q must be non-negative"):
        physical.check(prop.PropellerParams(c_q=-1.0), "p.yaml")
    assert physical.check(prop.PropellerParams(c_q=0.0)).C_q == 0.0
