"""The run's DDS domain: the user's ROS_DOMAIN_ID, or one on which no other node is seen."""

from __future__ import annotations

import random

import pytest

from infante_ros import discovery


def test_ros_domain_id_is_honoured(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert discovery.pick_domain() == 42
    monkeypatch.setenv("ROS_DOMAIN_ID", "forty")
    with pytest.raises(ValueError, match="ROS_DOMAIN_ID.*'forty'"):
        discovery.pick_domain()


def test_a_domain_with_another_node_on_it_is_passed_over(ros, monkeypatch):
    """``ros`` holds a node on this run's domain; with only that domain and one more to choose
    from, the probe must take the other one."""
    from rclpy.node import Node

    ros.add(Node("someone_else", context=ros.context))
    busy = ros.domain_id
    every = list(discovery.DOMAIN_RANGE)
    ros.spin_until(lambda: False, 0.2)
    assert any("/someone_else" in discovery.other_nodes_on(busy, wait_s=1.5) for _ in range(3))
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    # whichever order the candidates come in (discovery on a loaded machine can take seconds); another
    # run on this machine may take the free domain meanwhile: then the probe is right to refuse it, and
    # the test takes another free one
    def claimable(d: int) -> bool:  # not held by another run (a test worker's claim has no node on it)
        if not discovery.claim_domain(d):
            return False
        discovery.release_domain(d)
        return True

    for _attempt in range(3):
        free = next(d for d in every if d != busy and claimable(d) and not discovery.other_nodes_on(d))
        monkeypatch.setattr(discovery, "DOMAIN_RANGE", [busy, free])
        orders = {seed: random.Random(seed).sample([busy, free], 2)[0] for seed in range(6)}
        try:
            picked = []
            for seed in {orders[s]: s for s in orders}.values():
                picked.append(discovery.pick_domain(wait_s=3.0, seed=seed))
                discovery.release_domain(picked[-1])  # the next pick may take it again
        except RuntimeError:
            if discovery.other_nodes_on(free) or not claimable(free):
                continue  # someone else came onto it, or claimed it
            raise
        assert picked and all(d == free for d in picked), picked
        break
    else:
        pytest.fail("every free domain tried was taken by another run meanwhile")
    monkeypatch.setattr(discovery, "DOMAIN_RANGE", [busy])
    with pytest.raises(RuntimeError, match="no free DDS domain"):
        discovery.pick_domain(wait_s=3.0)


def test_a_domain_another_run_has_claimed_is_passed_over_before_any_node_is_up(monkeypatch, tmp_path):
    """Two runs probing at the same moment see nobody on a domain: the lock file settles it. A process
    that holds domain A's lock (and has no node on it) makes pick_domain take B; the lock goes with the
    process (killed, it leaves nothing to clean up)."""
    import subprocess
    import sys

    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    monkeypatch.setattr(discovery, "LOCK_DIR", str(tmp_path))
    a, b = 7, 8
    holder = subprocess.Popen([sys.executable, "-c", "import sys\nfrom infante_ros import discovery\n"
                               f"discovery.LOCK_DIR = {str(tmp_path)!r}\nassert discovery.claim_domain({a})\n"
                               "print('held', flush=True)\nsys.stdin.read()"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert not discovery.claim_domain(a)
        monkeypatch.setattr(discovery, "DOMAIN_RANGE", [a, b])
        monkeypatch.setattr(discovery, "other_nodes_on", lambda *args, **kwargs: [])  # nobody is up anywhere
        for seed in range(6):  # whichever domain the candidates start with
            assert discovery.pick_domain(seed=seed) == b
            assert not discovery.claim_domain(b)  # this process holds it now, a second claim is refused too
            discovery.release_domain(b)
        monkeypatch.setattr(discovery, "DOMAIN_RANGE", [a])
        with pytest.raises(RuntimeError, match="no free DDS domain"):
            discovery.pick_domain()
    finally:
        holder.kill()
        holder.wait()
    assert discovery.claim_domain(a)  # the holder is gone: so is its lock
    discovery.release_domain(a)


def test_a_lock_file_planted_as_a_symlink_is_not_followed(monkeypatch, tmp_path):
    """/tmp is everybody's: a symlink named like a domain's lock file must neither be followed (creating
    or opening its target) nor give the domain; the domain is passed over."""
    monkeypatch.setattr(discovery, "LOCK_DIR", str(tmp_path))
    target = tmp_path / "victim"
    (tmp_path / "infante-dds-domain-9.lock").symlink_to(target)
    assert not discovery.claim_domain(9)
    assert not target.exists()
