"""infante_core.samples: the navigation sample's copies with one field replaced are dataclasses.replace's."""

from __future__ import annotations

import dataclasses

from hypothesis import given
from hypothesis import strategies as st
from infante_core.samples import OdometrySample

finite = st.floats(-1e6, 1e6)


@given(st.lists(finite, min_size=13, max_size=13), st.one_of(st.none(), finite), finite, finite)
def test_with_depth_and_with_water_speed_are_dataclasses_replace(values, water, depth, speed):
    """Field for field (a field added to the sample and not to the copies fails here)."""
    sample = OdometrySample(*values, water_speed_mps=water)
    assert sample.with_depth(depth) == dataclasses.replace(sample, z=depth)
    assert sample.with_water_speed(speed) == dataclasses.replace(sample, water_speed_mps=speed)
    assert sample.with_depth(depth).with_water_speed(speed) == dataclasses.replace(
        sample, z=depth, water_speed_mps=speed)
    assert len(dataclasses.fields(OdometrySample)) == 14
