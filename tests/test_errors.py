"""One error base for what a user can cause; anything else keeps its traceback."""

from __future__ import annotations

import re

import numpy as np
import pytest
from infante_core.errors import InfanteError, InputError

from infante_bag.bag_diff import BagDiffError
from infante_bag.bag_reader import BagReadError
from infante_bag.bag_writer import BagError
from infante_bag.cdr_columns import CdrLayoutError
from infante_control.common.autopilot import MeasurementError, SetpointError
from infante_control.guidance.core import GuidanceConfigError
from infante_control.mpc.linear_mpc import PlantModel
from infante_control.scheduled.bank import BankError
from infante_missions.campaign import CampaignError
from infante_missions.campaign_engine import CampaignRunError
from infante_missions.scenario import ScenarioError
from infante_ros.conversions import OdometryError
from infante_sim.params import ParameterError


def test_every_typed_error_of_the_stack_is_an_infante_error():
    for error in (BagDiffError, BagReadError, BagError, CdrLayoutError, MeasurementError, SetpointError,
                  GuidanceConfigError, BankError, CampaignError, CampaignRunError, ScenarioError, OdometryError,
                  ParameterError, InputError):
        assert issubclass(error, InfanteError), error


def _plant(**change):
    fields = dict(A=np.eye(2), B=np.ones((2, 1)), B_d=np.ones((2, 1)), C_meas=np.eye(2), C_y=np.eye(2)[:1],
                  C_soft=np.eye(2)[1:], u_min=[-1.0], u_max=[1.0], du_max=[0.1])
    fields.update(change)
    return PlantModel(**fields)


@pytest.mark.parametrize("change, says", [
    ({"A": np.ones((2, 3))}, r"PlantModel\.A has shape \(2, 3\); it must be square"),
    ({"B": np.ones((3, 1))}, r"PlantModel\.B has shape \(3, 1\); it must have 2 rows"),
    ({"C_y": np.ones((1, 3))}, r"PlantModel\.C_y has shape \(1, 3\); it must have 2 columns"),
    ({"u_min": [-1.0, 0.0]}, r"PlantModel\.u_min has 2 entries; B has 1 inputs"),
    ({"u_min": [2.0]}, r"PlantModel\.u_min \[2\.0\] exceeds u_max \[1\.0\]"),
    ({"du_max": [0.0]}, r"PlantModel\.du_max must be > 0"),
    ({"A": np.array([[np.nan, 0.0], [0.0, 1.0]])}, r"PlantModel\.A has non-finite entries"),
    ({"B_d": np.ones(2)}, r"PlantModel\.B_d must be a matrix, got shape \(2,\)"),
])
def test_a_plant_model_names_the_matrix_and_its_shape(change, says):
    with pytest.raises(InputError, match=says):
        _plant(**change)
    _plant()  # the unchanged one is fine


def test_a_node_that_cannot_be_built_from_bad_input_says_one_line_and_a_bug_keeps_its_traceback(
        domain_id, monkeypatch, capsys):
    from infante_ros.spin import spin_node

    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_id))

    def bad_input():
        raise InputError("parameter 'dt_s' = -1.0: must be > 0 s")

    assert spin_node(bad_input) == 2
    assert capsys.readouterr().err.strip() == "parameter 'dt_s' = -1.0: must be > 0 s"
    for bug in (ValueError("operands could not be broadcast together"), np.linalg.LinAlgError("Singular matrix"),
                KeyError("points")):
        def broken(bug=bug):
            raise bug

        with pytest.raises(type(bug)):
            spin_node(broken)


@pytest.mark.parametrize("change, needle", [
    ({"sample_time_s": 0.0}, "sample_time_s"),
    ({"u_limit": float("nan")}, "u_limit"),
    ({"rate_limit": -1.0}, "rate_limit"),
    ({"error_limit": (2.0, 0.0)}, "error_limit[1]"),
    ({"points": []}, "points is empty"),
    ({"points": "reversed"}, "strictly increasing"),
    ({"points": "wrong shape"}, "2x8 matrix"),  # the depth loop: 4 measured, 2 integrated, 2 filter states
])
def test_a_velocity_form_loop_refuses_what_would_fly_wrongly(change, needle):
    """Limits, sample time, the design points' order and each gain's shape are checked when the loop is built,
    each error naming the argument (a wrong K was a numpy broadcast error at the first step)."""
    from infante_core.errors import InputError

    from infante_control.scheduled.bank import load_bank
    from infante_control.scheduled.velocity_form import VelocityFormLoop

    points = load_bank()["loops"]["vertical"]["points"]
    args = {"points": points, "n_meas": 4, "m": 2, "filter_rad_s": None, "sample_time_s": 0.1, "u_limit": 0.4363,
            "rate_limit": 0.5236, "error_limit": (2.0, 0.2), "n_int": 2}
    if change.get("points") == "reversed":
        change = {"points": points[::-1]}
    elif change.get("points") == "wrong shape":
        change = {"points": [dict(p, K=np.array(p["K"])[:, :6].tolist()) for p in points]}
    args.update(change)
    with pytest.raises(InputError, match=re.escape(needle)):
        VelocityFormLoop(**args)


@pytest.mark.parametrize("kwargs, needle", [({"thrust_min": 100.0, "thrust_max": 50.0}, "thrust_min"),
                                            ({"kp": -1.0}, "kp and ki"), ({"X_uu": float("inf")}, "X_uu")])
def test_the_surge_loop_refuses_impossible_limits_and_gains(kwargs, needle):
    from infante_core.errors import InputError

    from infante_control.common.surge import SurgeController

    args = {"X_uu": -50.0, "thrust_min": -100.0, "thrust_max": 500.0, "sample_time_s": 0.1} | kwargs
    with pytest.raises(InputError, match=needle):
        SurgeController(**args)
