"""The capture probability on worked cases: a body across the jaws, beyond the pads, turned."""

import numpy as np
import pytest

from dyngrasp.control.capture import Body, Jaws, capture_probability

JAWS = Jaws(xy=np.zeros(2), closing_yaw=0.0, opening_m=0.06, pad_length_m=0.022)


def fish(x=0.0, y=0.0, yaw=np.pi / 2, sigma_m=0.003, sigma_yaw=0.05):
    """A 10 x 2.6 cm body; yaw pi/2: its long axis across the closing axis (x), the good case."""
    return Body(np.array([x, y]), yaw, np.diag([sigma_m ** 2, sigma_m ** 2, sigma_yaw ** 2]), 0.10, 0.026)


def test_a_centred_body_across_the_jaws_is_captured():
    assert capture_probability(JAWS, fish()) > 0.95


def test_a_body_beyond_the_pads_is_not():
    assert capture_probability(JAWS, fish(x=0.05)) < 0.05      # outside the opening
    assert capture_probability(JAWS, fish(y=0.09)) < 0.05      # past the pads along the jaw


@pytest.mark.parametrize("yaw_deg, most", [(90, 1.0), (45, 0.05), (0, 0.01)])
def test_the_body_must_lie_across_the_closing_axis(yaw_deg, most):
    """At 90 deg to the jaws (long axis along the closing axis) 10 cm does not fit in 6 cm."""
    p = capture_probability(JAWS, fish(yaw=np.radians(yaw_deg)))
    assert p <= most and (yaw_deg != 90 or p > 0.95)


def test_uncertainty_lowers_the_chance():
    sure = capture_probability(JAWS, fish(x=0.01))
    unsure = capture_probability(JAWS, fish(x=0.01, sigma_m=0.02, sigma_yaw=0.4))
    assert sure > 0.9 and unsure < 0.6


def test_a_wider_opening_tolerates_more_error():
    narrow = Jaws(np.zeros(2), 0.0, 0.035, 0.022)
    assert capture_probability(narrow, fish(x=0.006)) < capture_probability(JAWS, fish(x=0.006))
