"""The one main loop every node uses: init, spin, clean shutdown (the ros2/demos jazzy pattern)."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def check_overrides(node) -> None:
    """Refuse parameters given to a node that it does not declare (a misspelt ``dt_sec``).

    rclpy ignores an override of an undeclared parameter; a user who sets one expects it to act.

    Raises
    ------
    ValueError
        Naming the unknown parameters and listing the known ones.
    """
    given = set(getattr(node, "_parameter_overrides", {}))
    known = set(node._parameters)
    unknown = sorted(given - known)
    if unknown:
        raise ValueError(f"node {node.get_name()}: unknown parameter(s) {unknown}; known: {sorted(known)}")


def spin_node(factory: Callable[[], object], args=None, until: Callable[[object], bool] | None = None,
              on_exit: Callable[[object], None] | None = None,
              exit_code: Callable[[object], int] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / SIGTERM (or ``until(node)``), always shut down.

    ``on_exit(node)`` runs before the node is destroyed (a recorder finishes its bag there).
    A ``ValueError`` raised while *building* the node (a bad parameter, a bad bank or scenario:
    every validation error of the stack is one) is printed as one line and gives exit 2. Once
    the node runs, nodes catch their own typed input errors; anything that escapes a callback is
    a bug and is not disguised as bad input.
    """
    rclpy.init(args=args)
    executor = SingleThreadedExecutor()
    node = None
    try:
        try:
            node = factory()
            check_overrides(node)
        except (ValueError, ParameterException) as exc:  # a bad parameter, bank, scenario: one line
            print(" ".join(str(exc).split()), file=sys.stderr)
            return 2
        executor.add_node(node)
        if until is None:
            executor.spin()
        else:
            while rclpy.ok() and not until(node):
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None and on_exit is not None:
            on_exit(node)
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return exit_code(node) if exit_code is not None and node is not None else 0
