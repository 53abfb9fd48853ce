"""The stack's main loop spins the executor in wall-time chunks (infante_ros.spin.WallChunkSpinner)."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_chunk_comes_back_while_events_keep_flowing(domain_id, executor):
    """A ping-pong that never pauses (each message answered at once) does not keep a chunk from ending.

    The run's stall and stop checks happen between chunks: a chunk that ran until the events ran
    out would miss them. Without the chunk's wall-clock timer the spin lasts until the whole flood
    is through; with it, the chunk ends long before (the count, not a wall-clock rate, is checked).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from std_msgs.msg import UInt32

    from infante_ros.spin import WallChunkSpinner

    flood = 100_000
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    spinner = (EventsExecutor if executor == "events" else SingleThreadedExecutor)(context=context)
    node = Node("chunk_probe", context=context)
    seen = []
    publisher = node.create_publisher(UInt32, "chunk_probe", 10)

    def answer(msg):
        seen.append(msg.data)
        if msg.data < flood:
            publisher.publish(UInt32(data=msg.data + 1))

    node.create_subscription(UInt32, "chunk_probe", answer, 10)
    spinner.add_node(node)
    try:
        chunks = WallChunkSpinner(spinner, node, 0.05)
        publisher.publish(UInt32(data=0))
        chunks.spin_chunk()
        first = len(seen)
        chunks.spin_chunk()  # and the next chunk goes on with the flow
        assert 0 < len(seen) and first < len(seen) < flood, (first, len(seen))
        chunks.close()
        assert not list(node.timers)
    finally:
        spinner.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)



def test_long_lived_frozen_leaves_out_what_lives_and_still_collects_new_cycles():
    """What lives at the block's start is out of the collector's generations; a cycle made inside is freed."""
    import gc
    import weakref

    from infante_ros.spin import long_lived_frozen

    class Cell:
        pass

    def tracked(obj) -> bool:
        return any(o is obj for o in gc.get_objects())  # (identity: some objects' == raises)

    before = Cell()
    with long_lived_frozen():
        assert gc.get_freeze_count() > 0 and not tracked(before)
        fresh = Cell()
        fresh.me = fresh
        gone = weakref.ref(fresh)
        del fresh
        gc.collect()
        assert gone() is None
    assert gc.get_freeze_count() == 0 and tracked(before)


def test_the_stack_flies_with_its_long_lived_heap_frozen(tmp_path, domain_id, monkeypatch):
    """Every chunk of a run spins with the heap frozen (else each full collection walks ~150 000 objects)."""
    import dataclasses
    import gc

    from infante_missions import stack
    from infante_missions.scenario import load_scenario
    from infante_ros.spin import WallChunkSpinner

    frozen = []
    spin_chunk = WallChunkSpinner.spin_chunk

    def spy(self):
        frozen.append(gc.get_freeze_count())
        return spin_chunk(self)

    monkeypatch.setattr(WallChunkSpinner, "spin_chunk", spy)
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=2.0)
    result = stack.run_in_process(scenario, "gs", tmp_path / "bag", domain_id=domain_id)
    assert result.completed and frozen and min(frozen) > 10_000
    assert gc.get_freeze_count() == 0  # and thawed once it is over


@pytest.mark.parametrize("raw", [False, True])
def test_the_ceiling_exchanges_what_the_stack_does_topic_for_topic(tmp_path, domain_id, monkeypatch, raw):
    """bench_ceiling's ping-pong (the denominator of stack_efficiency) carries, per topic, as many
    messages as a stack run of the same sim time records: a ceiling that dropped some (its recorder
    once kept one /clock message in ten) would be a flattering ceiling."""
    import dataclasses
    import sys
    from pathlib import Path

    from infante_missions import stack
    from infante_missions.scenario import load_scenario

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent / "scripts"))
    sys.modules.pop("benchmarks.ceiling", None)
    from benchmarks import ceiling as bench_ceiling

    seconds = 3.0
    ceiling = bench_ceiling.ceiling(seconds, domain_id, raw=raw)["received"]
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=seconds)
    recorded = stack.run_in_process(scenario, "mpc", tmp_path / "bag", domain_id=domain_id).recorded
    assert ceiling["/clock"] == 301 and set(ceiling) <= set(recorded)
    assert {topic: recorded[topic] for topic in ceiling} == ceiling
