"""The one main loop every node uses: init, spin, clean shutdown (the ros2/demos jazzy pattern)."""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import time
from collections.abc import Callable, Iterator

import rclpy
from infante_core.errors import InfanteError, InputError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

try:  # rclpy's C extension error (a bad --params-file, a context already shut down)
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy layouts
    RCLError = RuntimeError

#: Errors that building a node raises for bad input a user gave (a parameter, a file, a bag path):
#: the project's own (InfanteError), rclpy's parameter errors, and the OS's (a path). Anything else is a bug.
BAD_INPUT = (InfanteError, ParameterException, OSError)

#: A draining node (``spin_node(drain=...)``) stops taking messages once none has come for this long [s] ...
DRAIN_QUIET_S = 0.5
#: ... or once it has drained for this long [s], whichever comes first (a second Ctrl-C stops it at once).
DRAIN_MAX_S = 10.0


@contextlib.contextmanager
def long_lived_frozen() -> Iterator[None]:
    """While the block runs, the objects alive at its start are left out of the cyclic collector's passes.

    What a node or a stack holds for its whole run (the modules, rclpy, numpy and numba's kernels,
    the controllers' plans: about 150 000 tracked objects) would otherwise be walked by every full
    (generation 2) collection, 45-60 ms each, about one per 120 s of mission in the stack. The block
    starts with a collection, then ``gc.freeze()`` moves the survivors to the permanent generation;
    reference counting still frees them, only a cycle among them waits for ``gc.unfreeze()`` at the
    end. What the run allocates is collected as before.
    """
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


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
              exit_code: Callable[[object], int] | None = None,
              drain: Callable[[object], int] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / SIGTERM (or ``until(node)``), always shut down.

    ``on_exit(node)`` runs before the node is destroyed (a recorder finishes its bag there).
    ``drain(node)``, a count of what the node has taken (a recorder's messages): with it, Ctrl-C and
    SIGTERM do not shut the context down at once (rclpy's own handlers would, and the messages that
    DDS has delivered but the executor has not yet handed over would be lost). The node then keeps
    spinning until the count has not moved for :data:`DRAIN_QUIET_S` (at most :data:`DRAIN_MAX_S`; a
    second signal ends it at once), and only then ``on_exit`` runs. This is what keeps the last
    messages of a run whose recorder lags behind a fast simulator on a loaded machine.
    Bad input while *building* the node (a bad parameter, bank, scenario or file, a bag path that
    exists, a ``--params-file`` that rclpy cannot read) is printed as one line and gives exit 2.
    A Ctrl-C that lands while the executor takes a message or the context is shutting down ends
    the node like any other Ctrl-C (exit 0), without a traceback. Once the node runs, anything
    else that escapes a callback while the context is still up is a bug and keeps its traceback.
    """
    signals: list[int] = []
    try:
        if drain is None:
            rclpy.init(args=args)
        else:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (RCLError, RuntimeError, ValueError) as exc:  # e.g. a --params-file that is missing or not YAML
        print(f"cannot start the node: {_one_line(exc)}", file=sys.stderr)
        return 2
    if drain is not None:
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, lambda signum, _frame: signals.append(signum))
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
        with long_lived_frozen():  # what the node holds for its life, out of the full collections
            if until is None and drain is None:
                executor.spin()
            else:
                while rclpy.ok() and not signals and not (until is not None and until(node)):
                    executor.spin_once(timeout_sec=0.1)
                if drain is not None and signals and rclpy.ok():
                    _drain(executor, node, drain, signals)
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


def _drain(executor, node, count: Callable[[object], int], signals: list[int]) -> None:
    """Spin until ``count(node)`` stands still for DRAIN_QUIET_S (DRAIN_MAX_S at most, or a second signal)."""
    start = quiet_since = time.monotonic()
    last = count(node)
    while len(signals) < 2 and rclpy.ok():
        now = time.monotonic()
        if now - quiet_since >= DRAIN_QUIET_S or now - start >= DRAIN_MAX_S:
            return
        executor.spin_once(timeout_sec=0.05)
        current = count(node)
        if current != last:
            last, quiet_since = current, time.monotonic()


class WallChunkSpinner:
    """Spin an executor for chunks of wall time in the executor's own loop, not one call per event.

    ``spin_once`` per event costs a Python call and a ``Context.ok()`` per event (about 2 us; a
    lockstep run has about a thousand events per second of mission). ``spin_until_future_complete``
    loops in C++ for the EventsExecutor, but its timeout is not looked at while events flow, so a
    wall-clock timer on ``node`` (steady time: a sim-time clock would not tick in a stall)
    completes the chunk's future every ``period_s``; the caller looks at its run between chunks.
    """

    def __init__(self, executor, node, period_s: float):
        from rclpy.clock import Clock, ClockType

        self._executor, self._node, self._period_s = executor, node, period_s
        self._future = None
        self._timer = node.create_timer(period_s, self._end_chunk, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _end_chunk(self) -> None:
        future = self._future
        if future is not None and not future.done():
            future.set_result(None)

    def spin_chunk(self) -> None:
        """Handle events until the next tick of the timer (at most ``period_s`` of wall time, about)."""
        from rclpy.task import Future

        self._future = Future()
        try:
            # the timeout is only a backstop for an idle executor; the timer is what ends a busy chunk
            self._executor.spin_until_future_complete(self._future, timeout_sec=4 * self._period_s)
        finally:
            self._future = None

    def close(self) -> None:
        """Remove the timer (the node stays)."""
        self._node.destroy_timer(self._timer)
