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
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

try:  # rclpy's C extension error (a bad --params-file, a context already shut down)
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy layouts
    RCLError = RuntimeError

#: Errors that building a node raises for bad input a user gave (a parameter, a file, a bag path):
#: the project's own (InfanteError), rclpy's parameter errors, and the OS's (a path). Anything else is a bug.
BAD_INPUT = (InfanteError, ParameterException, OSError)

#: Wall time a node's executor spins in its own loop between two looks at the node's state [s].
SPIN_CHUNK_S = 0.1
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


def events_executor(context=None):
    """The EventsExecutor of rclpy on ``context`` (the default one if None).

    rclpy's factory first turns the faulthandler on for the standard error, which fails when that
    is no file (a test capturing it); the executor is then made as the factory makes it, without.
    """
    import io

    from rclpy.experimental import EventsExecutor

    try:
        return EventsExecutor(context=context)
    except io.UnsupportedOperation:
        from rclpy.impl.implementation_singleton import rclpy_implementation

        context = context if context is not None else rclpy.get_default_context()
        executor = rclpy_implementation.EventsExecutor(context)
        context.on_shutdown(executor.wake)
        return executor


def spin_node(factory: Callable[[], object], args=None, until: Callable[[object], bool] | None = None,
              on_exit: Callable[[object], None] | None = None,
              exit_code: Callable[[object], int] | None = None,
              drain: Callable[[object], int] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / SIGTERM (or ``until(node)``), always shut down.

    The executor is rclpy's EventsExecutor: it hands the node its messages in the order they
    arrived. (The SingleThreadedExecutor serves every entity one wait found ready before it waits
    again, each taking its *newest* message then: after one long callback a node took the sensors'
    samples of now with the /clock of before it, and refused them as "ahead of the clock"; on a
    loaded machine that lasted seconds.)
    ``on_exit(node)`` runs before the node is destroyed (a recorder finishes its bag there).
    ``drain(node)``, a count of what the node has taken (a recorder's messages): with it, Ctrl-C and
    SIGTERM do not shut the context down at once (rclpy's own handlers would, and the messages that
    DDS has delivered but the executor has not yet handed over would be lost). The node then keeps
    spinning until the count has not moved for :data:`DRAIN_QUIET_S` (at most :data:`DRAIN_MAX_S`; a
    second signal ends it at once), and only then ``on_exit`` runs. This is what keeps the last
    messages of a run whose recorder lags behind a fast simulator on a loaded machine.
    A node with an ``interference`` (:class:`infante_ros.publisher_guard.PublisherGuard`: a second
    publisher on one of its inputs) stops once it is set, and exits 3 unless ``exit_code`` says otherwise.
    Bad input while *building* the node (a bad parameter, bank, scenario or file, a bag path that
    exists, a ``--params-file`` that rclpy cannot read) is printed as one line and gives exit 2.
    A Ctrl-C or SIGTERM (wherever it lands: while the executor takes a message, while the context
    shuts down) ends the node with one line and exit 130, without a traceback, unless the node had
    already done its work (``until``). Once the node runs, anything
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
    executor = events_executor()
    node = None

    def interfered(n) -> bool:
        return bool(getattr(n, "interference", ""))

    def done(n) -> bool:
        return until is not None and until(n)

    interrupted = False
    try:
        try:
            node = factory()
            name = node.get_name()
            check_overrides(node)
        except BAD_INPUT as exc:  # a bad parameter, bank, scenario, file: one line
            print(_one_line(exc), file=sys.stderr)
            return 2
        executor.add_node(node)
        chunks = WallChunkSpinner(executor, node, SPIN_CHUNK_S)  # the events in C++, a look between chunks
        with long_lived_frozen():  # what the node holds for its life, out of the full collections
            while rclpy.ok() and not signals and not interfered(node) and not done(node):
                chunks.spin_chunk()
            interrupted = bool(signals) or not rclpy.ok()
            if drain is not None and signals and rclpy.ok():
                _drain(executor, node, drain, signals)
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    except (RCLError, RuntimeError):
        if rclpy.ok():  # the context is up: a real error, not a shutdown race
            raise
        interrupted = True
    finally:
        if node is not None and hasattr(node, "write_status"):
            node.write_status()  # its counts, for the run that started it (a status file, when asked for)
        if node is not None and on_exit is not None:
            on_exit(node)
        _quietly(executor.shutdown)
        if node is not None:
            _quietly(node.destroy_node)
        _quietly(rclpy.try_shutdown)
    if node is None:
        return 0
    if interrupted and not done(node) and not interfered(node):
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    if exit_code is not None:
        return exit_code(node)
    return 3 if interfered(node) else 0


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
