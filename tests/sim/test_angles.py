"""The fast signed angle agrees with atan2 to a few ulp in every quadrant."""

import math

from hypothesis import given
from hypothesis import strategies as st

from sim.kernels.angles import signed_angle


@given(a=st.floats(-math.pi, math.pi), r=st.floats(1e-6, 1e6))
def test_signed_angle_matches_atan2(a, r):
    s, c = r * math.sin(a), r * math.cos(a)
    assert abs(signed_angle(s, c) - math.atan2(s, c)) <= 2e-15


def test_axes():
    assert signed_angle(0.0, 1.0) == 0.0
    assert signed_angle(1.0, 0.0) == math.pi / 2
    assert signed_angle(-1.0, 0.0) == -math.pi / 2
    assert signed_angle(0.0, -1.0) == math.pi
