"""One error base for what a user can cause; anything else keeps its traceback."""

from __future__ import annotations

import numpy as np
import pytest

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
from infante_ros.errors import InfanteError, InputError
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
