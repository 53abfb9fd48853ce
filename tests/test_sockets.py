"""Localhost means localhost: with the default discovery every socket of a node is on the loopback.

The sockets are read from the kernel (/proc/<pid>/fd and /proc/net/{udp,udp6,tcp,tcp6}), as ``ss``
reads them. Allowed: addresses of 127.0.0.0/8, and multicast groups bound for receiving, provided
the group is joined on the loopback alone (/proc/net/igmp). The same reading of a node started with
rmw's own LOCALHOST range and no profile finds the sockets on 0.0.0.0 and on the machine's address
that the profile removes (the test would see them).
"""

from __future__ import annotations

import ipaddress
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _socket_inodes(pid: int) -> set[int]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[8:-1]))
    return inodes


def _address(hex_address: str) -> str:
    host, port = hex_address.split(":")
    raw = bytes.fromhex(host)
    if len(raw) == 4:
        ip = socket.inet_ntop(socket.AF_INET, raw[::-1])
    else:  # IPv6: four 32-bit words, each little-endian
        ip = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
    return f"{ip}:{int(port, 16)}"


def sockets_of(pid: int) -> list[str]:
    """The local address:port of every INET socket ``pid`` holds."""
    mine = _socket_inodes(pid)
    found = []
    for table in ("udp", "udp6", "tcp", "tcp6"):
        path = Path(f"/proc/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if int(fields[9]) in mine:
                found.append(_address(fields[1]))
    return found


def groups_joined() -> dict[str, set[str]]:
    """Multicast IPv4 groups joined per interface (/proc/net/igmp)."""
    joined: dict[str, set[str]] = {}
    device = ""
    for line in Path("/proc/net/igmp").read_text().splitlines()[1:]:
        if not line.startswith("\t"):
            device = line.split()[1]
        else:
            group = struct.pack("<I", int(line.split()[0], 16))
            joined.setdefault(device, set()).add(socket.inet_ntoa(group))
    return joined


def _node_sockets(env: dict, domain_id: int) -> list[str]:
    """A guidance node's sockets once it is up (its own process)."""
    env = dict(env, ROS_DOMAIN_ID=str(domain_id))
    proc = subprocess.Popen([sys.executable, "-c", (
        "import rclpy, sys, time\n"
        "rclpy.init()\n"
        "node = rclpy.create_node('socket_probe')\n"
        "sys.stdout.write('up\\n'); sys.stdout.flush()\n"
        "time.sleep(60)\n")], env=env, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "up"
        time.sleep(1.0)  # discovery's sockets are open once the participant is
        return sockets_of(proc.pid)
    finally:
        proc.kill()
        proc.wait()


@pytest.mark.skipif(not Path("/proc/net/igmp").exists(), reason="no /proc/net to read the sockets from")
def test_every_socket_is_on_the_loopback(domain_id):
    from infante_ros.discovery import localhost_only

    env = dict(os.environ)
    assert "loopback" in localhost_only(env)
    addresses = _node_sockets(env, domain_id)
    assert addresses, "no socket found: the reading is broken"
    for address in addresses:
        ip = ipaddress.ip_address(address.rsplit(":", 1)[0].strip("[]"))
        assert ip.is_loopback or ip.is_multicast, addresses
    for device, groups in groups_joined().items():
        if device != "lo":
            assert not any(ipaddress.ip_address(g) not in ipaddress.ip_network("224.0.0.0/24") for g in groups), \
                (device, groups)  # only the kernel's all-hosts group on a real interface


@pytest.mark.skipif(not Path("/proc/net/igmp").exists(), reason="no /proc/net to read the sockets from")
def test_without_the_profile_rmw_localhost_binds_beyond_the_loopback(domain_id):
    """The check can fail: rmw's own LOCALHOST range, no profile, has sockets on 0.0.0.0 or the machine's address."""
    env = {k: v for k, v in os.environ.items() if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE",
                                                             "FASTDDS_DEFAULT_PROFILES_FILE")}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    addresses = _node_sockets(env, domain_id)
    outside = [a for a in addresses if not (ipaddress.ip_address(a.rsplit(":", 1)[0].strip("[]")).is_loopback
                                            or ipaddress.ip_address(a.rsplit(":", 1)[0].strip("[]")).is_multicast)]
    assert outside, addresses
