#!/usr/bin/env python3
"""The mutation run: named mutants of physics, control and input handling, each against its tests.

  mutants.py            every mutant; a table; exit 0 when every one is killed, 1 otherwise
  mutants.py --list     the mutants, without running them
  mutants.py NAME ...   only those (a prefix of a name is enough)

Each mutant is one exact text replacement in one source file. It is applied to a temporary copy
of the workspace's Python packages, which goes first on PYTHONPATH for a pytest run of the tests
that should catch it (the working tree is never written); a mutant is killed when that run fails.
A replacement whose text is not found exactly once is reported as stale (the code moved on: update
the mutant). First, the chosen mutants' tests run once on the unmutated copy: if they fail there (a
test that reads a file the copy lacks), every mutant would look killed, and the run stops.
`make mutants` runs it; it is not part of `make test` (one pytest run per mutant).
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ArgumentParser  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SRC = REPO / "ros2_ws" / "src"
PACKAGES = ("infante_core", "infante_ros", "infante_sim", "infante_control", "infante_bag", "infante_nav",
            "infante_missions")


@dataclasses.dataclass(frozen=True)
class Mutant:
    """One bug a user could ship: ``old`` replaced by ``new`` in ``path`` (under ros2_ws/src), caught by ``tests``."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


_FOLLOWER = "infante_control/infante_control/guidance/follower.py"
_FOLLOWER_TESTS = "tests/test_follower.py"
_CONSENSUS = "infante_control/infante_control/coordination/consensus.py"
_FLEET_TESTS = "tests/test_fleet.py"
_EKF = "infante_nav/infante_nav/compiled_ekf.py"
_CAL_TESTS = "tests/test_dvl_calibration.py"
_WAVE_LOADS = "infante_sim/infante_sim/wave_loads.py"
_WAVE_LOAD_TESTS = "tests/test_wave_loads.py"
_SEPARATION = "infante_nav/infante_nav/wave_separation.py"
_FILTERING_TESTS = "tests/test_wave_filtering.py"
_BEAMS = "infante_sim/infante_sim/dvl_beams.py"
_ALTITUDE = "infante_control/infante_control/guidance/altitude.py"
_TERRAIN_TESTS = "tests/test_terrain.py"

MUTANTS = (
    Mutant("kinematics: sign of cos(phi) r tan(theta) in phi_dot", "infante_sim/infante_sim/model.py",
           "phi_dot = pr + (sphi * q + cphi * r) * tth", "phi_dot = pr + (sphi * q - cphi * r) * tth",
           ("tests/test_kinematics.py",)),
    Mutant("kinematics: sign of the w term of x_dot", "infante_sim/infante_sim/model.py",
           "+ (cpsi * sth * cphi + spsi * sphi) * w + current_ned[0])",
           "- (cpsi * sth * cphi + spsi * sphi) * w + current_ned[0])", ("tests/test_kinematics.py",)),
    Mutant("kinematics: the current left out of z_dot", "infante_sim/infante_sim/model.py",
           "z_dot = -sth * u + cth * sphi * v + cth * cphi * w + current_ned[2]",
           "z_dot = -sth * u + cth * sphi * v + cth * cphi * w", ("tests/test_kinematics.py",)),
    Mutant("plant: its own bow-plane clip x1.5", "infante_sim/infante_sim/model.py",
           "db_dot = _clip((_clip(cb, -lim, lim) - db) / tau, -rate, rate)",
           "db_dot = _clip((_clip(cb, -1.5 * lim, 1.5 * lim) - db) / tau, -rate, rate)", ("tests/test_limits.py",)),
    Mutant("plant: its own thrust limit gone", "infante_sim/infante_sim/model.py",
           "t_dot = (_clip(ct, t_min, t_max) - thrust) / tau_t", "t_dot = (ct - thrust) / tau_t",
           ("tests/test_limits.py",)),
    Mutant("GS: the autopilot's own fin limit x1.5", "infante_control/infante_control/scheduled/autopilot.py",
           "lim, rate = params.fin_limit, params.fin_rate_limit",
           "lim, rate = 1.5 * params.fin_limit, params.fin_rate_limit", ("tests/test_limits.py",)),
    Mutant("GS: the anti-windup removed (the compiled step, as flown)",
           "infante_control/infante_control/scheduled/velocity_form.py",
           "    if any_error:\n        pushes = False", "    if False:\n        pushes = False",
           ("tests/test_limits.py",)),
    Mutant("GS: the loops' own fin-rate limit removed", "infante_control/infante_control/scheduled/velocity_form.py",
           "u_i = min(max(new[m + i], -lim, u_old - rate * ts), lim, u_old + rate * ts)",
           "u_i = min(max(new[m + i], -lim), lim)", ("tests/test_limits.py",)),
    Mutant("GS: the measurements' derivative with the wrong sign",
           "infante_control/infante_control/scheduled/velocity_form.py",
           "x[2 * m + i] = (y[i] - y_prev[i]) / ts if has_prev else 0.0",
           "x[2 * m + i] = (y_prev[i] - y[i]) / ts if has_prev else 0.0",
           ("tests/test_gs.py::test_an_unsaturated_sample_is_the_discretized_systems_matrix_product",)),
    Mutant("GS: the discretized grid cached without its gains",
           "infante_control/infante_control/scheduled/velocity_form.py",
           "np.asarray(p[\"K\"], dtype=float).tobytes()", "b\"\"",
           ("tests/test_gs.py::test_the_grid_cache_gives_the_matrices_a_loop_would_compute",)),
    Mutant("GS: each fin clipped on its own (the move not scaled as one)",
           "infante_control/infante_control/scheduled/velocity_form.py",
           "    if m > 1:\n        scale = 1.0", "    if False:\n        scale = 1.0",
           ("tests/test_gs.py::test_a_pitch_at_low_speed_with_full_thrust_is_flown_out_with_a_saturated_bow",
            "tests/test_gs.py::test_a_bow_override_of_two_and_a_half_seconds_is_flown_out")),
    Mutant("surge: the anti-windup removed", "infante_control/infante_control/common/surge.py",
           "        if raw == thrust or (raw > thrust) != (error > 0):", "        if True:", ("tests/test_limits.py",)),
    Mutant("MPC: the fin-rate limit x2", "infante_control/infante_control/mpc/autopilot.py",
           "du = self.params.fin_rate_limit * self.preset.vertical.sample_time_s",
           "du = 2.0 * self.params.fin_rate_limit * self.preset.vertical.sample_time_s", ("tests/test_limits.py",)),
    Mutant("MPC: the held input's weight counted once (move blocking)",
           "infante_control/infante_control/mpc/formulation.py",
           "uses = np.array([1] * (hu - 1) + [hp - hu + 1], dtype=float)", "uses = np.ones(hu)",
           ("tests/test_mpc_cost.py",)),
    Mutant("MPC: the output weight not squared", "infante_control/infante_control/mpc/formulation.py",
           "Qy = np.diag(np.square(s.output_weights))", "Qy = np.diag(s.output_weights)",
           ("tests/test_mpc_cost.py",)),
    Mutant("MPC: the rate penalty not from the previous input", "infante_control/infante_control/mpc/formulation.py",
           "Mq[iu(0):iu(0) + m, 2 * ny + n + m:] = -2.0 * w.Sdu",
           "Mq[iu(0):iu(0) + m, 2 * ny + n + m:] = 0.0 * w.Sdu",
           ("tests/test_mpc_cost.py",)),
    Mutant("stamps: a negative stamp accepted", "infante_core/infante_core/stamps.py",
           "if not math.isfinite(stamp) or stamp < 0.0:", "if not math.isfinite(stamp):",
           ("tests/test_stamps.py", "tests/test_doctests.py")),
    Mutant("compiled plant: RK4's weights", "infante_sim/infante_sim/compiled_model.py",
           "state[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])",
           "state[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k2[i] + k4[i])", ("tests/test_compiled_model.py",)),
    Mutant("lean loop: the autopilot given the navigation depth, not the depth sensor's",
           "infante_missions/infante_missions/closed_loop.py",
           "meas = OdometrySample(t, m[1], m[2], m[13], m[4]", "meas = OdometrySample(t, m[1], m[2], m[3], m[4]",
           ("tests/test_compiled_model.py",)),
    Mutant("lean loop: the Gauss-Markov current without its pull to the mean",
           "infante_sim/infante_sim/compiled_model.py",
           "cur[j] = current_mean[j] + gm_a * (cur[j] - current_mean[j]) + gm_b * kicks[i, j]",
           "cur[j] = gm_a * cur[j] + gm_b * kicks[i, j]", ("tests/test_compiled_model.py",)),
    Mutant("MPC problem cache: keyed without the model's numbers",
           "infante_control/infante_control/mpc/linear_mpc.py",
           "parts += [field.name.encode(), repr(value.shape).encode(), value.tobytes()]",
           "parts += [field.name.encode(), repr(value.shape).encode()]", ("tests/test_mpc.py",)),
    Mutant("MPC: the box no longer wins over the rate limit", "infante_control/infante_control/mpc/step_kernels.py",
           "        out[i] = min(max(v, lo[i]), hi[i])", "        out[i] = v",
           ("tests/test_integrity.py", "tests/test_mpc.py")),
    Mutant("MPC: the measured fins not clipped to their box",
           "infante_control/infante_control/mpc/step_kernels.py",
           "        u[i] = min(max(u_applied[i], u_min[i]), u_max[i])", "        u[i] = u_applied[i]",
           ("tests/test_integrity.py", "tests/test_mpc.py")),
    Mutant("bag writer: a message index entry pointing past its record", "infante_bag/infante_bag/bag_writer.py",
           "            index.records.append((log_time_ns, buffer.tell()))",
           "            index.records.append((log_time_ns, buffer.tell() + 1))",
           ("tests/test_bags.py",)),
    Mutant("bags: CDR alignment ignored by the column reader", "infante_bag/infante_bag/cdr_columns.py",
           "    return pos + (-rel) % a", "    return pos", ("tests/test_bags.py",)),
    Mutant("bags: a string's length not pinned in a layout", "infante_bag/infante_bag/cdr_columns.py",
           "        layout.checks.append((pos, length))\n", "", ("tests/test_bags.py",)),
    Mutant("recorder: an empty /tf taken for a stamped message", "infante_bag/infante_bag/recorder_node.py",
           "            if log_time is not None:  # (None: an empty /tf", "            if True:  # (None: an empty /tf",
           ("tests/test_integrity.py",)),
    Mutant("guidance: the crab filter bypassed (the raw crab)", "infante_control/infante_control/guidance/laws.py",
           "        if self.crab_rad is None or self.bandwidth_rad_s == 0.0:",
           "        if True:", ("tests/test_as_flown.py",)),
    Mutant("guidance: the crab filter's rate state dropped (a first-order lag)",
           "infante_control/infante_control/guidance/laws.py",
           "        crab = self.crab_rad + self.rate_rad_s * dt + 2.0 * k * error",
           "        crab = self.crab_rad + 2.0 * k * error", ("tests/test_as_flown.py",)),
    Mutant("review: the slowest-mode check always holds", "infante_control/infante_control/design/review.py",
           "claim(\"gs.vertical.slowest_time_constant\", tau <= VERTICAL_TIME_CONSTANT_MAX_S, tau,",
           "claim(\"gs.vertical.slowest_time_constant\", True, tau,",
           ("tests/test_review.py::test_a_check_that_fails_is_flagged_in_the_html_and_on_stderr_and_exits_4",)),
    Mutant("review: the sampled controller without the hold's direct term",
           "infante_control/infante_control/design/analysis.py", "    D = E @ into\n", "    D = 0.0 * (E @ into)\n",
           ("tests/test_gs.py::test_sampled_disk_margins_as_flown_at_every_grid_speed",)),
    Mutant("metrics: the first-peak lobe runs to the end of the segment",
           "infante_missions/infante_missions/metrics.py",
           "lobe = past[crossed[0]:crossed[0] + back[0]] if len(back) else past[crossed[0]:]",
           "lobe = past[crossed[0]:]", ("tests/test_as_flown.py",)),
    Mutant("sensors: white noise scaled by sqrt(dt) instead of 1/sqrt(dt)", "infante_sim/infante_sim/sensors.py",
           "0.0, p.gyro_noise_density / math.sqrt(dt), 3)", "0.0, p.gyro_noise_density * math.sqrt(dt), 3)",
           ("tests/test_sensors.py",)),
    Mutant("sensors: a pressure outlier burst that never ends", "infante_sim/infante_sim/sensors.py",
           "offset, burst[1] = burst[2], burst[1] - 1", "offset = burst[2]", ("tests/test_sensors.py",)),
    Mutant("navigation: the sign of gravity's pitch component in the prediction",
           "infante_nav/infante_nav/compiled_ekf.py", "gb0, gb1, gb2 = g * -math.sin(theta),",
           "gb0, gb1, gb2 = g * math.sin(theta),", ("tests/test_ekf_arithmetic.py",)),
    Mutant("navigation: the heading's coupling into the position left out of Phi",
           "infante_nav/infante_nav/compiled_ekf.py",
           "Phi[0, 6] = (-R[1, 0] * v0 + -R[1, 1] * v1 + -R[1, 2] * v2) * dt\n    Phi[1, 6] = (",
           "Phi[0, 6] = 0.0\n    Phi[1, 6] = 0.0 * (", ("tests/test_ekf_arithmetic.py",)),
    Mutant("navigation: Joseph's form without its K R K' term", "infante_nav/infante_nav/compiled_ekf.py",
           "Pn = IKH @ P @ IKH.T + K @ R @ K.T", "Pn = IKH @ P @ IKH.T", ("tests/test_ekf_arithmetic.py",)),
    Mutant("navigation: the z-gyro bias's random walk left out of Q", "infante_nav/infante_nav/compiled_ekf.py",
           "    P[10, 10] += q[5] * dt", "    P[10, 10] += 0.0 * q[5] * dt", ("tests/test_ekf_arithmetic.py",)),
    Mutant("navigation: the AHRS heading measured without its bias state", "infante_nav/infante_nav/ekf.py",
           "H[0, PSI] = H[0, BH] = 1.0", "H[0, PSI] = 1.0", ("tests/test_navigation.py",)),
    Mutant("navigation: the Mahalanobis gate never rejects", "infante_nav/infante_nav/ekf.py",
           "if nis >= gate.threshold ** 2:", "if nis >= gate.threshold ** 2 * 1e12:", ("tests/test_navigation.py",)),
    Mutant("navigation: the z-gyro bias left out of the published yaw-rate variance",
           "infante_nav/infante_nav/navigator.py",
           "        twist[5, 5] += f.P[10, 10]\n", "",
           ("tests/test_ekf_arithmetic.py::test_the_published_covariances_carry_the_filters_terms",)),
    Mutant("refusal log: the token bucket refilled without its cap", "infante_core/infante_core/stamps.py",
           "self._tokens = min(float(self.burst), self._tokens + (now - self._last) * self.rate_per_s)",
           "self._tokens = self._tokens + (now - self._last) * self.rate_per_s",
           ("tests/test_stamps.py::test_the_refusal_log_after_an_idle_spell_allows_a_burst_not_the_whole_spell",)),
    Mutant("simulator: a burst that leaves the envelope is not taken back to the step that left it",
           "infante_sim/infante_sim/sim_node.py", "                sim.rewind_advance(k)", "                pass",
           ("tests/test_integrity.py::test_a_silent_controller_loses_the_run",)),
    Mutant("simulator: a burst runs compiled through the command timeout (no safe mode within it)",
           "infante_sim/infante_sim/simulator.py", "return self.command_timeout <= 0 or (", "return True or (",
           ("tests/test_compiled_model.py",)),
    Mutant("stack loop: the chunk's wall-clock timer does nothing", "infante_ros/infante_ros/spin.py",
           "            future.set_result(None)", "            pass",
           ("tests/test_spin_chunks.py::test_a_chunk_comes_back_while_events_keep_flowing[events]",)),
    Mutant("navigation: a far-future IMU stamp taken", "infante_nav/infante_nav/navigator.py",
           "if time_s - self.filter.time > MAX_IMU_GAP_S:", "if time_s - self.filter.time > 1e12:",
           ("tests/test_nav_stack.py::test_a_hostile_reading_is_one_counted_refusal_and_the_estimate_stays_finite",
            "tests/test_navigation.py::test_a_bad_reading_is_refused_counted_and_leaves_the_estimate_finite")),
    Mutant("navigation: the run judged on the cross-track the guidance saw, not the true one",
           "infante_missions/infante_missions/closed_loop.py",
           "true_cross.append(true_cross_track(guidance.path, setpoint.path_leg, s[0], s[1]))",
           "true_cross.append(true_cross_track(guidance.path, setpoint.path_leg, meas.x, meas.y))",
           ("tests/test_navigation.py",)),
    # this round: the suite on two cores, the recorder's drain, typed guidance settings
    Mutant("disk margin: the frequency search stops before no frequency can raise mu",
           "infante_control/infante_control/design/analysis.py",
           "if sigma[i] * (1.0 + 1e-9) <= worst_mu:", "if sigma[i] * 0.9 <= worst_mu:",
           ("tests/test_gs.py::test_the_simultaneous_disk_margin_is_python_controls_figure_in_fewer_slicot_calls",)),
    Mutant("recorder: rclpy's own signal handling (no drain before the bag is finished)",
           "infante_bag/infante_bag/recorder_node.py",
           "on_exit=_finish, drain=lambda node: sum(node.received.values()))", "on_exit=_finish)",
           ("tests/test_recorder.py::test_a_signal_right_after_a_burst_loses_none_of_it",)),
    Mutant("domains: a domain another run has claimed is taken anyway", "infante_ros/infante_ros/discovery.py",
           "        if not claim_domain(domain_id):\n            continue\n", "        claim_domain(domain_id)\n",
           ("tests/test_discovery.py::test_a_domain_another_run_has_claimed_is_passed_over_before_any_node_is_up",)),
    Mutant("guidance settings: a bool taken as a float", "infante_control/infante_control/guidance/settings.py",
           "if isinstance(value, (int, float)) and not isinstance(value, bool):\n            return float(value)",
           "if isinstance(value, (int, float)):\n            return float(value)",
           ("tests/test_paths.py::test_guidance_settings_are_typed_and_checked_at_construction",)),
    Mutant("recorder: the pending batch left unwritten at close", "infante_bag/infante_bag/recorder_node.py",
           "        self._write_pending()\n        if not self.failure and not self.writer.closed:",
           "        if not self.failure and not self.writer.closed:",
           ("tests/test_recorder.py::test_stamped_messages_are_written_in_batches_the_flush_timer_and_close_write",)),
    Mutant("recorder: the flush timer leaves the pending batch in memory", "infante_bag/infante_bag/recorder_node.py",
           "        self._write_pending()\n        if self.failure:\n            return\n        try:\n"
           "            self.writer.flush()",
           "        if self.failure:\n            return\n        try:\n            self.writer.flush()",
           ("tests/test_recorder.py::test_stamped_messages_are_written_in_batches_the_flush_timer_and_close_write",)),
    Mutant("simulator messages: the twist published in FRD, not FLU", "infante_ros/infante_ros/instant_messages.py",
           "*frd_to_flu((u, v, w)), *frd_to_flu((p, q, r))", "u, v, w, *frd_to_flu((p, q, r))",
           ("tests/test_cdr_templates.py",)),
    Mutant("simulator messages: /tf's rotation one slot off", "infante_ros/infante_ros/instant_messages.py",
           'transform.rotation.{c}" for c in "xyzw")', 'transform.rotation.{c}" for c in "wxyz")',
           ("tests/test_cdr_templates.py",)),
    Mutant("simulator: a non-finite compiled step taken as finite", "infante_sim/infante_sim/simulator.py",
           "if not is_finite_state(new_state):  # either plant", "if False:",
           ("tests/test_simulator_core.py::test_non_finite_state_stops_the_simulator",)),
    Mutant("bag diff: payloads of one size taken as equal", "infante_bag/infante_bag/bag_diff.py",
           "return all(x[o:o + n] == y[o:o + n] for o, n in cached[1])", "return True",
           ("tests/test_bags.py::test_a_diff_compares_fields_not_the_alignment_padding",)),
    Mutant("bags: the array attitudes' pitch in ENU's sign", "infante_bag/infante_bag/bag_reader.py",
           "np.stack([roll, -pitch, heading], axis=1)", "np.stack([roll, pitch, heading], axis=1)",
           ("tests/test_bags.py::test_the_array_attitudes_are_the_scalar_ones_to_the_bit",)),
    Mutant("control messages: all commands in one source's layout", "infante_ros/infante_ros/control_messages.py",
           "data = encoder.encode(source, sec, nanosec,", "data = encoder.encode(None, sec, nanosec,",
           ("tests/test_cdr_templates.py",)),
    Mutant("control messages: a status's counters swapped", "infante_ros/infante_ros/control_messages.py",
           '"rejected_inputs", "late_steps", "input_age_s")', '"late_steps", "rejected_inputs", "input_age_s")',
           ("tests/test_cdr_templates.py",)),
    Mutant("cdr templates: the template's bytes between fields taken one byte late",
           "infante_ros/infante_ros/cdr_templates.py",
           "= base[position:offsets[i]]", "= base[position + 1:offsets[i] + 1]",
           ("tests/test_cdr_templates.py",)),
    Mutant("cdr inputs: the odometry's twist read one double early", "infante_ros/infante_ros/cdr_inputs.py",
           "*_SIX.unpack_from(data, at + _ODOMETRY_TWIST_AT))", "*_SIX.unpack_from(data, at + _ODOMETRY_TWIST_AT - 8))",
           ("tests/test_cdr_inputs.py",)),
    Mutant("cdr inputs: the speed log taken in FLU, not FRD", "infante_ros/infante_ros/cdr_inputs.py",
           "u, v, w = flu_to_frd(_THREE.unpack_from(data, at))", "u, v, w = _THREE.unpack_from(data, at)",
           ("tests/test_cdr_inputs.py",)),
    Mutant("cdr inputs: a string without its NUL read as if it had one", "infante_ros/infante_ros/cdr_inputs.py",
           "if end > len(data) or data[end - 1] != 0:", "if end > len(data):", ("tests/test_cdr_inputs.py",)),
    Mutant("cdr inputs: every message through the slow path", "infante_ros/infante_ros/cdr_inputs.py",
           "    if data[:_HEADER_BYTES] != LITTLE_ENDIAN_CDR:", "    if True:", ("tests/test_cdr_inputs.py",)),
    Mutant("cdr inputs: a truncated depth read past its end", "infante_ros/infante_ros/cdr_inputs.py",
           "if at >= 0 and at + 16 <= len(data):", "if at >= 0 and at + 8 <= len(data):",
           ("tests/test_cdr_inputs.py",)),
    Mutant("controller: bytes that are no sensor message let through",
           "infante_control/infante_control/nodes/autopilot_node.py",
           "        except CdrError as exc:\n            self._reject(what, str(exc))",
           "        except ZeroDivisionError as exc:\n            self._reject(what, str(exc))",
           ("tests/test_stamps.py::test_bytes_that_are_no_message_cannot_silence_a_controller",)),
    # issue 40: sensors that cannot be spoofed between two graph checks, honest verdicts, start-up in any order
    Mutant("guard: a reader that has matched two publishers takes their messages",
           "infante_ros/infante_ros/publisher_guard.py", "        if matched <= publishers:\n", "        if True:\n",
           ("tests/test_publisher_guard.py",)),
    Mutant("navigation: a rejected sensor re-acquired without its span of time",
           "infante_nav/infante_nav/ekf.py",
           "spanned = self.time - self._rejected_since[sensor] >= gate.reacquire_span_s - 1e-9",
           "spanned = True", ("tests/test_filter_integrity.py",)),
    Mutant("navigation: rejected readings taken to agree whatever their scatter", "infante_nav/infante_nav/ekf.py",
           "    return chi2_sum <= _agreement_bound(m * (K - 2)), now", "    return True, now",
           ("tests/test_filter_integrity.py",)),
    Mutant("navigation: a GNSS fix taken with the antenna under water", "infante_nav/infante_nav/navigator.py",
           "        if depth > reach:", "        if False:", ("tests/test_filter_integrity.py",)),
    Mutant("navigation: a fix's own sigma taken below the datasheet's", "infante_nav/infante_nav/ekf.py",
           "sigma = floor if sigma_m is None else max(floor, float(sigma_m))",
           "sigma = floor if sigma_m is None else float(sigma_m)", ("tests/test_filter_integrity.py",)),
    Mutant("navigation: readings stamped faster than the sensor reads taken", "infante_nav/infante_nav/navigator.py",
           "if last is not None and time_s - last < MIN_PERIOD_SHARE * self._period[sensor] - 1e-9:",
           "if False:", ("tests/test_filter_integrity.py",)),
    Mutant("simulator: the run starts without waiting for its first command", "infante_sim/infante_sim/sim_node.py",
           "        self.first_command_pending = self.wait_for_first_command\n",
           "        self.first_command_pending = False\n",
           ("tests/test_startup.py::test_a_paced_run_holds_at_t_0_until_a_late_controller_answers_and_drops_nothing",)),
    Mutant("controller: a stamp judged against a stale clock",
           "infante_control/infante_control/nodes/autopilot_node.py",
           "if gate.refusal(stamp, self._now()) is not None and refresh_sim_clock(self):", "if False:",
           ("tests/test_publisher_guard.py::test_a_controller_judges_a_stamp_against_the_clock_that_has_arrived",)),
    Mutant("verdict: the safe command flown not a degradation", "infante_missions/infante_missions/verdict.py",
           "        if self.safe_command_episodes:\n", "        if False:\n",
           ("tests/test_startup.py::test_a_run_in_which_the_safe_command_flew_is_degraded_and_exits_5",)),
    Mutant("simulator: a command's source logged as it came", "infante_sim/infante_sim/sim_node.py",
           "f\"dropped command from {printable(command.source)}: {refusal} \"",
           "f\"dropped command from {command.source}: {refusal} \"",
           ("tests/test_startup.py::test_strings_from_the_wire_are_escaped_before_they_are_logged",)),
    Mutant("domains: a descriptor of the lock file taken for a claim without its lock",
           "infante_ros/infante_ros/discovery.py",
           "        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the same open file",
           "        pass  # the same open file",
           ("tests/test_startup.py::test_only_an_inherited_claim_lets_a_node_skip_the_look_for_a_second_stack",)),
    Mutant("stack: the run flies with every long-lived object in the full collections",
           "infante_missions/infante_missions/stack.py", "        with long_lived_frozen():  # the nodes",
           "        if True:  # the nodes",
           ("tests/test_spin_chunks.py::test_the_stack_flies_with_its_long_lived_heap_frozen",)),
    Mutant("follower: the approach angle turned away from the path", _FOLLOWER,
           "        delta = -k_th * th\n", "        delta = k_th * th\n",
           (_FOLLOWER_TESTS + "::test_from_100_m_off_and_facing_away_it_joins_the_circle_without_a_loop_or_an_"
            "overshoot",)),
    Mutant("follower: the sign of a_v's adaptation", _FOLLOWER,
           'a["a_v"].update(u_w * v_hat * z, dt)', 'a["a_v"].update(-u_w * v_hat * z, dt)',
           (_FOLLOWER_TESTS + "::test_the_adaptation_moves_each_estimate_towards_the_plant_it_flies",)),
    Mutant("follower: the sign of b's adaptation", _FOLLOWER,
           'a["b"].update(u_w * u_w * rudder * z, dt)', 'a["b"].update(-u_w * u_w * rudder * z, dt)',
           (_FOLLOWER_TESTS + "::test_the_adaptation_moves_each_estimate_towards_the_plant_it_flies",)),
    Mutant("follower: no projection of the estimates", _FOLLOWER,
           "self.value = min(max(self.value + self.rate * derivative * dt, self.low), self.high)",
           "self.value = self.value + self.rate * derivative * dt",
           (_FOLLOWER_TESTS + "::test_the_projection_holds_each_estimate_in_its_box_and_keeps_its_sign",)),
    Mutant("follower: a wrong term of r_d' (delta's second derivative)", _FOLLOWER,
           "dd_delta = 2.0 * k_th * k_d * k_d * th * sech2", "dd_delta = -2.0 * k_th * k_d * k_d * th * sech2",
           (_FOLLOWER_TESTS + "::test_the_backstepping_uses_the_true_derivative_of_the_yaw_rate_reference",)),
    Mutant("follower: the windowed curvature's slope left out of r_d'", _FOLLOWER,
           "psi_d_ddot = kappa_ref * s_ddot + kappa_ref_slope * s_dot * s_dot + delta_ddot - beta_acc",
           "psi_d_ddot = kappa_ref * s_ddot + delta_ddot - beta_acc",
           (_FOLLOWER_TESTS + "::test_the_backstepping_uses_the_true_derivative_of_the_yaw_rate_reference",)),
    Mutant("follower: the sign of the yaw damping's model term in the rudder", _FOLLOWER,
           '- a["a_r"].value * u_w * r_d - cross_flow', '+ a["a_r"].value * u_w * r_d - cross_flow',
           (_FOLLOWER_TESTS + "::test_from_100_m_off_and_facing_away_it_joins_the_circle_without_a_loop_or_an_"
            "overshoot",)),
    Mutant("follower: an approach angle above pi/2 accepted", _FOLLOWER,
           "and 0.0 < self.approach_angle_rad <= math.pi / 2):", "and 0.0 < self.approach_angle_rad <= math.pi):",
           (_FOLLOWER_TESTS + "::test_a_gain_that_would_void_the_lyapunov_argument_is_refused_naming_it",)),
    Mutant("autopilot node: a path follower's rudder flown however old it is",
           "infante_control/infante_control/nodes/autopilot_node.py",
           'if not getattr(sp, "commands_rudder_and_thrust", False) or t - self.setpoint_time <= STALE_DIRECT_S:',
           'if True:',
           (_FOLLOWER_TESTS + "::test_a_controller_flies_the_followers_rudder_only_while_it_is_fresh",)),
    Mutant("autopilot: a setpoint's rudder flown without the follower's flag",
           "infante_control/infante_control/common/autopilot.py",
           'if getattr(setpoint, "commands_rudder_and_thrust", False) is not True:',
           'if not math.isfinite(getattr(setpoint, "rudder_rad", math.nan)):',
           (_FOLLOWER_TESTS + "::test_the_setpoint_message_carries_the_follower_and_a_default_message_leaves_the_"
            "rudder_to_the_autopilot",)),
    Mutant("consensus: the disagreement's sign", _CONSENSUS, "                total += gamma_m - other",
           "                total += other - gamma_m",
           (_FLEET_TESTS + "::test_three_vehicles_close_up_on_their_legs_over_a_lossy_channel",)),
    Mutant("consensus: no saturation of the speed correction", _CONSENSUS,
           "return self.speed - min(max(correction, -s.max_correction_mps), s.max_correction_mps)",
           "return self.speed - correction",
           (_FLEET_TESTS + "::test_the_consensus_slows_the_leader_speeds_the_laggard_and_saturates",)),
    Mutant("consensus: a neighbour's last value not predicted", _CONSENSUS,
           "return m.gamma_m + self.speed * (t - m.stamp_s)", "return m.gamma_m",
           (_FLEET_TESTS + "::test_the_consensus_slows_the_leader_speeds_the_laggard_and_saturates",)),
    Mutant("consensus: a silent neighbour never dropped", _CONSENSUS,
           "if m is None or t - m.stamp_s > self.settings.neighbour_timeout_s:", "if m is None:",
           (_FLEET_TESTS + "::test_a_coordinator_takes_only_its_neighbours_newer_messages_and_forgets_a_silent_"
            "one",)),
    Mutant("consensus: the event trigger inverted", _CONSENSUS,
           "if abs(gamma_m - believed) <= s.event_threshold_m and",
           "if abs(gamma_m - believed) > s.event_threshold_m and",
           (_FLEET_TESTS + "::test_event_triggered_sending_speaks_when_the_neighbours_estimate_has_drifted_or_for_a_"
            "heartbeat",)),
    Mutant("acoustic channel: no delay", "infante_sim/infante_sim/acoustic.py",
           "heapq.heappush(self._queue, (t + self.settings.delay_s, self._order, receiver, message))",
           "heapq.heappush(self._queue, (t, self._order, receiver, message))",
           (_FLEET_TESTS + "::test_the_channel_delays_drops_and_gives_each_vehicle_its_slot",)),
    Mutant("report: the pitch panel draws the MPC's pitch-rate limit as its pitch limit",
           "infante_missions/infante_missions/report.py",
           'context["pitch_limit_rad"] = float(load_preset(mpc_preset).vertical.soft_limits[0])',
           'context["pitch_limit_rad"] = float(load_preset(mpc_preset).vertical.soft_limits[-1])',
           ("tests/test_report_figures.py::test_the_pitch_panel_names_the_mpc_presets_own_soft_limit",)),
    Mutant("report: the heading error not wrapped", "infante_missions/infante_missions/report_figures.py",
           'e = np.angle(np.exp(1j * (v["psi"] - _hold(v["t"], s.setpoint["t"], s.setpoint["heading_rad"]))))',
           'e = v["psi"] - _hold(v["t"], s.setpoint["t"], s.setpoint["heading_rad"])',
           ("tests/test_report_figures.py::test_heading_and_its_setpoint_are_drawn_wrapped_the_same_way_and_their_"
            "difference_wrapped",)),
    Mutant("report: thinning drops the bucket's extremes", "infante_missions/infante_missions/report_figures.py",
           "keep = [base, base + k - 1, lowest, highest, np.flatnonzero(np.isnan(y))]",
           "keep = [base, base + k - 1, np.flatnonzero(np.isnan(y))]",
           ("tests/test_report_figures.py::test_thinning_keeps_every_peak_and_gap",)),
    Mutant("report: an error axis that need not show zero", "infante_missions/infante_missions/report_figures.py",
           'yaxis["rangemode"] = "tozero"', 'yaxis["rangemode"] = "normal"',
           ("tests/test_report_figures.py::test_the_navigation_figure_shows_zero_on_every_axis_and_the_three_sigma_"
            "bounds",)),
    Mutant("live view: a late client's latched topics sent to every client", "infante_bag/infante_bag/live_view.py",
           "self.channels[topic][0].log(latest[0], log_time=latest[1], sink_id=sink_id)",
           "self.channels[topic][0].log(latest[0], log_time=latest[1])",
           ("tests/test_viewers.py::test_a_late_client_gets_the_latched_topics_and_the_sim_time",)),
    Mutant("run topics: the aim point declared without a path", "infante_missions/infante_missions/scenario.py",
           '        if scenario.guidance.get("path", "none") != "none":\n            names.append(t.LOS_TARGET)',
           "        names.append(t.LOS_TARGET)",
           ("tests/test_missions.py::test_a_bag_declares_exactly_the_topics_its_run_publishes",)),
    Mutant("namespace: a vehicle's topics left in the default vehicle's", "infante_ros/infante_ros/topics.py",
           "    return vehicle + name[len(DEFAULT_VEHICLE_PREFIX):]", "    return name",
           ("tests/test_vehicle_namespace.py::test_a_namespaced_stack_flies_on_its_own_topics_and_frames",)),
    Mutant("namespace: a vehicle's frames left unprefixed", "infante_ros/infante_ros/conversions.py",
           "            header.frame_id = vehicle_frame(header.frame_id, vehicle)",
           "            header.frame_id = header.frame_id",
           ("tests/test_vehicle_namespace.py::test_a_namespaced_stack_flies_on_its_own_topics_and_frames",)),
    Mutant("inspect_bag: a metadata file list taken as a list when it is a string",
           "infante_bag/infante_bag/bag_reader.py",
           "if not isinstance(files, list) or not files or not all(isinstance(f, str) and f for f in files):",
           "if not files:",
           ("tests/test_damaged_bags.py::test_an_unreadable_metadata_yaml_falls_back_to_the_mcap_with_a_warning",)),
    Mutant("fleet lockstep: no barrier (each vehicle's simulator runs on its own)",
           "infante_sim/infante_sim/fleet_lockstep.py",
           "return any(m.sim.time < t - 1e-9 for m in self.live() if m is not member)", "return False",
           ("tests/test_fleet_lockstep.py::test_a_member_ahead_waits_for_the_one_behind_and_the_clock_is_the_"
            "furthest_behind",)),
    Mutant("fleet: the guidance ignores the formation's speed",
           "infante_control/infante_control/nodes/guidance_node.py",
           "        self.core.speed_override_mps = self.formation_speed_mps\n",
           "        pass\n",
           ("tests/test_fleet_stack.py::test_three_stacks_close_up_their_formation_over_the_lossy_channel",)),
    Mutant("fleet: the channel delivers nothing", "infante_sim/infante_sim/fleet_lockstep.py",
           "                    self.members[receiver].deliver_coordination(message, self.clock_s)",
           "                    pass",
           ("tests/test_fleet_stack.py::test_three_stacks_close_up_their_formation_over_the_lossy_channel",)),
    Mutant("fleet: a lost vehicle does not fail the run", "infante_missions/infante_missions/fleet_stack.py",
           "completed=not (stop_reason or lost)", "completed=not stop_reason",
           ("tests/test_fleet_stack.py::test_a_vehicle_lost_mid_mission_is_reported_and_the_others_fly_on",)),
    Mutant("dvl calibration: the misalignment Jacobian's sign", _EKF, "H[i, 13 + j] = gain * SJ[i, j]",
           "H[i, 13 + j] = -gain * SJ[i, j]", (_CAL_TESTS, "tests/test_ekf_arithmetic.py")),
    Mutant("dvl calibration: the Euler-rate map left out of the Jacobian", _EKF, "SJ = skew @ J", "SJ = skew",
           ("tests/test_ekf_arithmetic.py",)),
    Mutant("dvl: the lever arm not compensated in sway", _EKF,
           "vl[1] = x[4] + rate[2] * lever[0] - rate[0] * lever[2]", "vl[1] = x[4]",
           (_CAL_TESTS, "tests/test_ekf_arithmetic.py")),
    Mutant("dvl calibration: the scale factor's prior not given", "infante_nav/infante_nav/ekf.py",
           "variances[DVL_SCALE] = n.dvl_scale_factor_sigma ** 2", "variances[DVL_SCALE] = 0.0", (_CAL_TESTS,)),
    Mutant("dvl calibration: the filter told the unit's own errors", "infante_sim/infante_sim/sensor_dispersion.py",
           "    dvl = dataclasses.replace(dvl, scale_factor=0.0, misalignment_roll=0.0, misalignment_pitch=0.0,\n"
           "                              misalignment_yaw=0.0, sound_speed_error=0.0)\n",
           "\n", (_CAL_TESTS,)),
    Mutant("dvl: a re-acquisition widens every state its row touches", "infante_nav/infante_nav/ekf.py",
           "widened=((3,), (4,), (5,))", "widened=None",
           (_CAL_TESTS + "::test_a_dvl_reacquisition_widens_the_velocity_not_the_calibration_or_the_gyro_bias",)),
    Mutant("pressure: the density scale left out of the depth's row", "infante_nav/infante_nav/ekf.py",
           "H[0, DENSITY_SCALE] = port", "H[0, DENSITY_SCALE] = 0.0",
           (_CAL_TESTS + "::test_the_depth_estimate_carries_the_pressure_depths_offset_and_density_when_"
                         "told_of_them",)),
    Mutant("water track: the current's column of the Jacobian", _EKF, "H[i, 18] = gain * d_current[i, 0]",
           "H[i, 18] = 0.0", (_CAL_TESTS + "::test_water_track_learns_the_current_and_carries_the_velocity_when_"
                                          "bottom_lock_is_lost",)),
    Mutant("water track: the current not taken out of the velocity", _EKF, "        vl = vl - Rt @ current\n",
           "", (_CAL_TESTS + "::test_water_track_learns_the_current_and_carries_the_velocity_when_bottom_lock_"
                             "is_lost",)),
    Mutant("pressure: the port's lever arm not compensated", "infante_nav/infante_nav/ekf.py",
           "predicted = (1.0 + self.x[DENSITY_SCALE]) * port + self.x[DEPTH_OFFSET]",
           "predicted = (1.0 + self.x[DENSITY_SCALE]) * self.x[2] + self.x[DEPTH_OFFSET]",
           (_CAL_TESTS + "::test_a_pressure_port_ahead_of_the_origin_reads_the_pitch_and_the_filter_told_of_it_"
                         "takes_it_out",)),
    Mutant("gnss: the antenna's mast not compensated", "infante_nav/infante_nav/ekf.py",
           "predicted = self.x[0:2] + np.array(mast[0:2])", "predicted = self.x[0:2]",
           (_CAL_TESTS + "::test_a_gnss_mast_aft_of_the_origin_is_compensated_with_the_heading",)),
    Mutant("earth rate: not taken out of the measured rate", _EKF, "    wx, wy, wz = wx - e0, wy - e1, wz - e2\n", "",
           (_CAL_TESTS + "::test_gyros_that_read_the_earths_rate_are_compensated_by_a_filter_told_the_latitude",
            "tests/test_ekf_arithmetic.py")),
    Mutant("earth rate: its heading derivative left out of Phi", _EKF,
           "    Phi[6, 6] += ((-de1) * sf + (-de2) * cf) / ct * dt\n", "", ("tests/test_ekf_arithmetic.py",)),
    Mutant("waves: the pressure's wave head left out of its row", "infante_nav/infante_nav/ekf.py",
           "H[0, WAVE_HEAD] = 1.0 if n.wave_frequency_rad_s > 0 else 0.0", "H[0, WAVE_HEAD] = 0.0",
           ("tests/test_wave_sensing.py::test_the_wave_states_keep_the_depth_estimate_off_the_waves_and_consistent",)),
    Mutant("waves: the encounter frequency's sign (the filter's and the separator's)", _SEPARATION,
           "return max(abs(w0 - w0 * w0 / gravity * along), MIN_ENCOUNTER_FREQUENCY)",
           "return max(abs(w0 + w0 * w0 / gravity * along), MIN_ENCOUNTER_FREQUENCY)",
           ("tests/test_wave_sensing.py::test_the_encounter_frequency_is_higher_into_the_waves_and_lower_with_them",
            _FILTERING_TESTS)),
    Mutant("waves: the sensor does not read them", "infante_sim/infante_sim/sensors.py",
           "pressure = self.pressure.measure(time_s, port_depth, wave)",
           "pressure = self.pressure.measure(time_s, port_depth, 0.0)",
           ("tests/test_wave_sensing.py::test_the_sensor_reads_the_waves_dynamic_pressure_at_its_port",)),
    Mutant("drift: a straight leg not cut where its line ends", "infante_nav/infante_nav/consistency.py",
           "on = on[along <= length]", "on = on", (_CAL_TESTS + "::test_straight_leg_drift_is_the_error_the_leg_"
                                                   "added_over_the_distance_flown_on_it",)),
    Mutant("wave loads: the Froude-Krylov force's sign", _WAVE_LOADS, "f0, f1, f2 = ms * ab0, ms * ab1, ms * ab2",
           "f0, f1, f2 = -ms * ab0, -ms * ab1, -ms * ab2", (_WAVE_LOAD_TESTS,)),
    Mutant("wave loads: diffraction with the added mass's sign turned", _WAVE_LOADS,
           "out[7] = fk[2] - (Z_wdot * a0[2] + Z_qdot * qd)", "out[7] = fk[2] + (Z_wdot * a0[2] + Z_qdot * qd)",
           (_WAVE_LOAD_TESTS,)),
    Mutant("wave loads: the decay with depth growing", _WAVE_LOADS, "eh = math.exp(-k * z)",
           "eh = math.exp(-k * z * 0.9)", (_WAVE_LOAD_TESTS,)),
    Mutant("wave loads: the pitch moment's lever turned", _WAVE_LOADS, "fk[4] += bz * f0 - bx * f2",
           "fk[4] += bz * f0 + bx * f2", (_WAVE_LOAD_TESTS,)),
    Mutant("wave loads: the flow added to the velocity, not taken from it", "infante_sim/infante_sim/model.py",
           "ur, vr, wr, qr, rr = u - wave[0], v - wave[1], w - wave[2], q - wave[3], r - wave[4]",
           "ur, vr, wr, qr, rr = u + wave[0], v + wave[1], w + wave[2], q - wave[3], r - wave[4]",
           (_WAVE_LOAD_TESTS,)),
    Mutant("wave loads: taken at the step's start, not its middle", "infante_sim/infante_sim/simulator.py",
           "return (self.steps + 0.5) * self.dt", "return self.steps * self.dt",
           (_WAVE_LOAD_TESTS,)),
    Mutant("wave filter: the wave motion left out of the depth it explains", _SEPARATION,
           "self.H = np.array([[0.0, 1.0, 1.0, 0.0],", "self.H = np.array([[0.0, 0.0, 1.0, 0.0],",
           (_FILTERING_TESTS,)),
    Mutant("wave filter: the controllers given the raw estimate", "infante_missions/infante_missions/closed_loop.py",
           "                meas = separator.update(meas)\n", "                separator.update(meas)\n",
           (_FILTERING_TESTS + "::test_the_controllers_are_given_the_separated_depth_only_with_the_wave_filter",)),
    Mutant("envelope: a pure-core run's pitch bound on the signed pitch",
           "infante_missions/infante_missions/campaign.py",
           "| (np.abs(theta) > bounds.max_pitch_rad))", "| (theta > bounds.max_pitch_rad))",
           (_FILTERING_TESTS + "::test_a_pure_core_run_that_leaves_its_envelope_is_failed",)),
    Mutant("terrain: the beams' ray without its depth step", _BEAMS,
           "new = np.maximum((seabed.depth_at(points[:, 0], points[:, 1]) - p[2]) / safe, 0.0)",
           "new = np.maximum((seabed.depth_at(np.full(4, p[0]), np.full(4, p[1])) - p[2]) / safe, 0.0)",
           (_TERRAIN_TESTS + "::test_the_beams_ranges_over_a_plane_are_the_analytical_ones_and_lock_needs_three",)),
    Mutant("terrain: bottom lock asking for more beams than the unit has", _BEAMS, "MIN_BEAMS_FOR_LOCK = 3",
           "MIN_BEAMS_FOR_LOCK = 5",
           (_TERRAIN_TESTS + "::test_the_beams_ranges_over_a_plane_are_the_analytical_ones_and_lock_needs_three",)),
    Mutant("terrain: the slope feed-forward's sign", _ALTITUDE,
           "lead = s.lead_s * self.seabed_rate_mps if s.slope_feedforward else 0.0",
           "lead = -s.lead_s * self.seabed_rate_mps if s.slope_feedforward else 0.0", (_TERRAIN_TESTS,)),
    Mutant("terrain: the minimum-altitude guard gone", _ALTITUDE,
           "setpoint = min(setpoint, depth_m - (s.min_altitude_m - altitude_m))", "setpoint = setpoint",
           (_TERRAIN_TESTS + "::test_the_altitude_mode_follows_a_ramp_leads_it_and_guards_the_minimum",)),
    Mutant("terrain: the seabed's grade halved", "infante_sim/infante_sim/seabed.py",
           "depth = mean_depth_m + slope_pct / 100.0 * (np.clip(along, start, end) - start)",
           "depth = mean_depth_m + slope_pct / 200.0 * (np.clip(along, start, end) - start)", (_TERRAIN_TESTS,)),
    Mutant("terrain: a hull on the seabed not lost", "infante_missions/infante_missions/campaign.py",
           "hit = np.flatnonzero(true_altitude < HULL_CLEARANCE_M)", "hit = np.flatnonzero(true_altitude < -1e9)",
           (_TERRAIN_TESTS + "::test_a_run_whose_hull_meets_the_seabed_is_lost",)),
)


def _pythonpath(root: Path) -> str:
    paths = [str(root / package) for package in PACKAGES]
    return os.pathsep.join(paths + [os.environ.get("PYTHONPATH", "")])


def baseline_passes(mutants, work: Path) -> tuple[bool, str]:
    """Whether every listed test passes on the unmutated temporary copy (else a kill would mean nothing)."""
    noop = Mutant("baseline", mutants[0].path, mutants[0].old, mutants[0].old,
                  tuple(dict.fromkeys(t for m in mutants for t in m.tests)))
    verdict, seconds = run_mutant(noop, work)
    return verdict == "SURVIVED", f"{seconds:.1f} s"


def run_mutant(mutant: Mutant, work: Path) -> tuple[str, float]:
    """'killed', 'SURVIVED' or 'stale' (the text to replace is not there exactly once), and the seconds taken."""
    start = time.perf_counter()
    source = (SRC / mutant.path).read_text(encoding="utf-8")
    if source.count(mutant.old) != 1:
        return "stale", 0.0
    root = work / "src"
    if root.exists():
        shutil.rmtree(root)
    for package in PACKAGES:
        shutil.copytree(SRC / package / package, root / package / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    (root / mutant.path.split("/", 1)[0] / mutant.path.split("/", 1)[1]).write_text(
        source.replace(mutant.old, mutant.new), encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=_pythonpath(root), NUMBA_CACHE_DIR=str(work / "numba"))
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *mutant.tests],
                          cwd=REPO, env=env, capture_output=True, text=True)
    return ("killed" if done.returncode != 0 else "SURVIVED"), time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", help="run only the mutants whose names start with these")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.names or any(m.name.startswith(n) for n in args.names)]
    if not chosen:
        print(f"mutants.py: no mutant is named {' or '.join(map(repr, args.names))} (see --list)", file=sys.stderr)
        return 2
    if args.list:
        for m in chosen:
            print(f"{m.name}  [{m.path}; {', '.join(m.tests)}]")
        return 0
    results = []
    with tempfile.TemporaryDirectory(prefix="infante-mutants-") as tmp:
        ok, took = baseline_passes(chosen, Path(tmp))
        if not ok:  # e.g. a test that reads a file the copy lacks: every mutant would look killed
            print(f"mutants.py: the tests fail on the unmutated copy ({took}): no kill would mean anything",
                  file=sys.stderr)
            return 1
        print(f"baseline   {took:>8s}  the tests pass on the unmutated copy", flush=True)
        for m in chosen:
            verdict, seconds = run_mutant(m, Path(tmp))
            results.append((m, verdict, seconds))
            print(f"{verdict:9s} {seconds:6.1f} s  {m.name}", flush=True)
    killed = sum(1 for _, v, _ in results if v == "killed")
    print(f"\n{killed} of {len(results)} mutants killed"
          + "".join(f"\n  {v}: {m.name}" for m, v, _ in results if v != "killed"))
    return 0 if killed == len(results) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
