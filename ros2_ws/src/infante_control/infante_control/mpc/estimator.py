"""The MPC's offset-free estimator: a steady-state Kalman filter on the model with an input disturbance.

Offset-free tracking follows MATLAB MPC Toolbox's idea of an unmeasured disturbance model with an
observer: a constant *input* disturbance d (a generalized acceleration on chosen states, the
model's ``B_d``) is estimated with a steady-state Kalman filter on the augmented model

    [x; d]_{k+1} = Aa [x; d]_k + Ba u_k,   y_k = Ca [x; d]_k,
    Aa = [[A, B_d], [0, I]],  Ba = [B; 0],  Ca = [C_meas, 0],

from the measured outputs, and enters the predictions. (An output disturbance on depth, MATLAB's
default, is not observable here: depth is a pure integrator.) The corrected estimate is
``E_prior x_prior + L y`` with ``E_prior = I - L Ca``. Reference: Pannocchia & Rawlings, AIChE J.
49(2), 2003. Numpy and scipy, no rclpy.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
from infante_core.errors import InputError

from infante_control.mpc.formulation import Discretized
from infante_control.mpc.settings import MpcSettings, PlantModel


@dataclasses.dataclass(frozen=True)
class DisturbanceEstimator:
    """The augmented model (Aa, Ba, Ca), the steady-state gain L and the prior's map E_prior."""

    Aa: np.ndarray
    Ba: np.ndarray
    Ca: np.ndarray
    L: np.ndarray
    E_prior: np.ndarray


def design_estimator(d: Discretized, model: PlantModel, settings: MpcSettings) -> DisturbanceEstimator:
    """The steady-state Kalman filter on [x; d] for ``settings``' noise (diagonal covariances).

    ``process_noise``: first the n states', then the nd disturbances'; ``measurement_noise``: one
    per measured output; empty: 1e-4 on the states and outputs, 1e-3 on the disturbances.

    Raises
    ------
    InputError
        When the disturbance model is not detectable from the measured outputs.
    """
    s, n, m, nd, p, Ad, Bd, Bdd = settings, d.n, d.m, d.nd, d.p, d.Ad, d.Bd, d.Bdd
    Aa = np.block([[Ad, Bdd], [np.zeros((nd, n)), np.eye(nd)]])
    Ca = np.hstack([model.C_meas, np.zeros((p, nd))])
    Qn = np.diag(s.process_noise) if s.process_noise else np.diag([1e-4] * n + [1e-3] * nd)
    Rn = np.diag(s.measurement_noise) if s.measurement_noise else np.diag([1e-4] * p)
    obs = np.vstack([np.hstack([np.eye(n) - Ad, -Bdd]), np.hstack([model.C_meas, np.zeros((p, nd))])])
    if np.linalg.matrix_rank(obs) < n + nd:
        raise InputError("the disturbance model is not detectable from the measured outputs")
    Pk = scipy.linalg.solve_discrete_are(Aa.T, Ca.T, Qn, Rn)
    L = Pk @ Ca.T @ np.linalg.inv(Ca @ Pk @ Ca.T + Rn)
    return DisturbanceEstimator(Aa, np.vstack([Bd, np.zeros((nd, m))]), Ca, L, np.eye(n + nd) - L @ Ca)


def initial_estimate(model: PlantModel, nd: int, y_meas: np.ndarray) -> np.ndarray:
    """The estimate a cold start takes from a measurement: the least-squares states, no disturbance."""
    return np.concatenate([np.linalg.pinv(model.C_meas) @ y_meas, np.zeros(nd)])
