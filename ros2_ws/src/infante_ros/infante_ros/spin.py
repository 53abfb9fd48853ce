"""The one main loop every node uses: init, spin, clean shutdown (the ros2/demos jazzy pattern)."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from infante_core.errors import InfanteError, InputError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

try:  # rclpy's C extension error (a bad --params-file, a context already shut down)
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy layouts
    RCLError = RuntimeError

#: Errors that building a node raises for bad input a user gave (a parameter, a file, a bag path):
#: the project's own (InfanteError), rclpy's parameter errors, and the OS's (a path). Anything else is a bug.
BAD_INPUT = (InfanteError, ParameterException, OSError)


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
        raise InputError(f"node {node.get_name()}: unknown parameter(s) {unknown}; known: {sorted(known)}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _quietly(action: Callable[[], object]) -> None:
    """Run a shutdown step; once the context is gone (Ctrl-C raced it) its errors say nothing new."""
    try:
        action()
    except (RCLError, RuntimeError, ExternalShutdownException):
        pass


def spin_node(factory: Callable[[], object], args=None, until: Callable[[object], bool] | None = None,
              on_exit: Callable[[object], None] | None = None,
              exit_code: Callable[[object], int] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / SIGTERM (or ``until(node)``), always shut down.

    ``on_exit(node)`` runs before the node is destroyed (a recorder finishes its bag there).
    Bad input while *building* the node (a bad parameter, bank, scenario or file, a bag path that
    exists, a ``--params-file`` that rclpy cannot read) is printed as one line and gives exit 2.
    A Ctrl-C that lands while the executor takes a message or the context is shutting down ends
    the node like any other Ctrl-C (exit 0), without a traceback. Once the node runs, anything
    else that escapes a callback while the context is still up is a bug and keeps its traceback.
    """
    try:
        rclpy.init(args=args)
    except (RCLError, RuntimeError, ValueError) as exc:  # e.g. a --params-file that is missing or not YAML
        print(f"cannot start the node: {_one_line(exc)}", file=sys.stderr)
        return 2
    executor = SingleThreadedExecutor()
    node = None
    try:
        try:
            node = factory()
            check_overrides(node)
        except BAD_INPUT as exc:  # a bad parameter, bank, scenario, file: one line
            print(_one_line(exc), file=sys.stderr)
            return 2
        executor.add_node(node)
        if until is None:
            executor.spin()
        else:
            while rclpy.ok() and not until(node):
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RCLError, RuntimeError):
        if rclpy.ok():  # the context is up: a real error, not a shutdown race
            raise
    finally:
        if node is not None and on_exit is not None:
            on_exit(node)
        _quietly(executor.shutdown)
        if node is not None:
            _quietly(node.destroy_node)
        _quietly(rclpy.try_shutdown)
    return exit_code(node) if exit_code is not None and node is not None else 0
