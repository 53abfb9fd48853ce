"""A run's verdict: its health counts and the exit code they give (pure Python, no rclpy).

Every mode of running the stack (in one process, a process per node, paced or in lockstep) fills
the same :class:`RunHealth` from what the nodes counted (in one process, their attributes; a
process per node, their status files), and :func:`exit_code` turns it and the run's outcome into
the scripts' exit code. The codes, one table for every script:

=====  ===============================================================================
 code  meaning
=====  ===============================================================================
 0     the run flew as asked
 1     a bug (its traceback is printed); the simulator node alone: its state diverged
 2     bad input (a flag, a file, a field), refused before any work
 3     the run failed: the vehicle left its envelope, the simulation diverged, another
       publisher or stack was on the domain, a node died, the run stalled or was cut short
 4     ``review_design.py``: a claim of the design review does not hold
 5     degraded: the vehicle was kept, but the safe command flew (the simulator's, after
       its command timeout, or the controller's own) or the controller's commands were
       missed or dropped while the run went on; the counts say which
 130   interrupted (Ctrl-C, SIGTERM); what ran is recorded
=====  ===============================================================================
"""

from __future__ import annotations

import dataclasses

EXIT_OK = 0
EXIT_DIVERGED = 1
EXIT_BAD_INPUT = 2
EXIT_FAILED = 3
EXIT_REVIEW_FAILED = 4
EXIT_DEGRADED = 5
EXIT_INTERRUPTED = 130


@dataclasses.dataclass
class RunHealth:
    """What a run's nodes counted about the run itself (not about the vehicle's motion).

    Attributes
    ----------
    commands_applied : int
        Commands the simulator took.
    commands_missed : int
        Lockstep instants stepped with the held command: none came within ``lockstep_hold_s``.
    commands_dropped : int
        Commands refused for their stamp (for another instant, outside the paced window) while the
        run went on (the last answer after its end is expected and not counted).
    commands_rejected : int
        Commands refused for their content (not finite, malformed).
    safe_command_episodes, safe_command_s : int, float
        Times the simulator put its safe command on (no accepted command for ``command_timeout_s``),
        and the sim time flown on it [s].
    controller_safe_commands : int
        Commands the controller itself published in its safe mode (odometry lost, no QP solution).
    samples_refused_ahead : int
        Controller input samples refused for a stamp ahead of its clock (or not a sim time).
    late_steps : int
        Controller steps taken on a sample older than one control period.
    """

    commands_applied: int = 0
    commands_missed: int = 0
    commands_dropped: int = 0
    commands_rejected: int = 0
    safe_command_episodes: int = 0
    safe_command_s: float = 0.0
    controller_safe_commands: int = 0
    samples_refused_ahead: int = 0
    late_steps: int = 0

    @property
    def degraded_reasons(self) -> list[str]:
        """Why the run is degraded (empty: it is not), each with its count.

        Examples
        --------
        >>> RunHealth(commands_applied=600).degraded_reasons
        []
        >>> RunHealth(safe_command_episodes=2, safe_command_s=3.5, commands_dropped=23).degraded_reasons
        ['the safe command flew 3.5 s (2 episodes)', '23 commands dropped for their stamp']
        """
        reasons = []
        if self.safe_command_episodes:
            reasons.append(f"the safe command flew {self.safe_command_s:g} s ({self.safe_command_episodes} "
                           f"episode{'s' if self.safe_command_episodes > 1 else ''})")
        if self.controller_safe_commands:
            reasons.append(f"the controller sent {self.controller_safe_commands} safe commands")
        if self.commands_missed:
            reasons.append(f"{self.commands_missed} lockstep instants stepped without their command")
        if self.commands_dropped:
            reasons.append(f"{self.commands_dropped} commands dropped for their stamp")
        return reasons

    def as_dict(self) -> dict:
        """The counts by name (for metrics.json)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_counts(cls, simulator: dict, controller: dict) -> RunHealth:
        """From the simulator's and the controller's status (their status files' keys; missing ones 0)."""
        return cls(commands_applied=int(simulator.get("applied_commands", 0)),
                   commands_missed=int(simulator.get("missed_commands", 0)),
                   commands_dropped=int(simulator.get("dropped_commands_during_run", 0)),
                   commands_rejected=int(simulator.get("rejected_commands", 0)),
                   safe_command_episodes=int(simulator.get("safe_command_episodes", 0)),
                   safe_command_s=float(simulator.get("safe_command_s", 0.0)),
                   controller_safe_commands=int(controller.get("safe_commands", 0)),
                   samples_refused_ahead=int(controller.get("refused_ahead", 0)),
                   late_steps=int(controller.get("late_steps", 0)))


def exit_code(completed: bool, health: RunHealth | None, interrupted: bool = False) -> int:
    """The exit code of one run (see the module's table): interrupted, failed, degraded or 0.

    Examples
    --------
    >>> exit_code(True, RunHealth()), exit_code(True, RunHealth(safe_command_episodes=1))
    (0, 5)
    >>> exit_code(False, RunHealth()), exit_code(True, None, interrupted=True)
    (3, 130)
    """
    if interrupted:
        return EXIT_INTERRUPTED
    if not completed:
        return EXIT_FAILED
    if health is not None and health.degraded_reasons:
        return EXIT_DEGRADED
    return EXIT_OK
