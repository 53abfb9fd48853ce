"""An embedded dask cluster that only this process can use: TLS with throw-away certificates, no HTTP.

``distributed.LocalCluster(dashboard_address=None)`` still serves dask's HTTP pages (health,
JSON, Prometheus) on 127.0.0.1:8787 and the workers serve theirs on random ports, and anyone on
the machine who connects to the scheduler's plain TCP port can run code on the workers. Here:

- every comm is ``tls://`` with ``distributed.security.Security.temporary()``: a certificate
  made in memory for this cluster (needs ``cryptography``), required of both ends, so a client
  without it is refused at the handshake;
- the scheduler and the workers start no HTTP server unless a dashboard is asked for
  (``dashboard=True``: the scheduler's pages on 127.0.0.1, a free port, printed by the caller).
"""

from __future__ import annotations

import logging

from distributed import Nanny, Scheduler, SpecCluster, Worker
from distributed.security import Security


class _NoHttp:
    """Mixin: no HTTP server (dask's Scheduler and Worker always start one otherwise)."""

    def start_http_server(self, routes, dashboard_address, default_port=0, ssl_options=None):  # noqa: ARG002
        from distributed.http.routing import RoutingApplication

        self.http_application = RoutingApplication([])  # what dask's code reads; nothing listens
        self.http_server = None


class QuietScheduler(_NoHttp, Scheduler):
    """A dask Scheduler with no HTTP server."""


class QuietWorker(_NoHttp, Worker):
    """A dask Worker with no HTTP server."""


def private_cluster(workers: int, dashboard: bool = False) -> tuple[SpecCluster, Security]:
    """``workers`` single-threaded worker processes and a scheduler on 127.0.0.1, TLS only.

    Returns the cluster and the :class:`~distributed.security.Security` a client needs
    (``Client(cluster, security=security)``; ``Client(cluster)`` takes the cluster's own).
    """
    security = Security.temporary()
    scheduler_cls = Scheduler if dashboard else QuietScheduler
    scheduler = {"cls": scheduler_cls, "options": {
        "host": "127.0.0.1", "protocol": "tls://", "security": security,
        "dashboard_address": "127.0.0.1:0" if dashboard else None, "dashboard": dashboard}}
    worker = {"cls": Nanny, "options": {
        "nthreads": 1, "host": "127.0.0.1", "protocol": "tls://", "security": security,
        "worker_class": QuietWorker, "dashboard_address": None,
        "silence_logs": logging.CRITICAL}}
    cluster = SpecCluster(scheduler=scheduler, workers={i: worker for i in range(workers)}, security=security,
                          silence_logs=logging.CRITICAL)
    return cluster, security
