"""``LinkClient.stats``: the rates and latency percentiles over its window, against a count
and ``numpy.percentile`` of the same arrivals."""

from __future__ import annotations

import numpy as np

from drone_link.link.endpoints import Endpoints
from drone_link.messages import Estimate, YawRate
from station.link_client import ClientConfig, LinkClient, Received


def test_rates_and_latency_are_those_of_the_arrivals_in_the_window() -> None:
    rng = np.random.default_rng(7)
    now = [100.0]
    client = LinkClient(Endpoints(), config=ClientConfig(), clock=lambda: now[0])
    window_s = client.config.stats_window_s
    arrivals = []  # (topic, monotonic arrival [s], latency [s])
    for t in np.sort(rng.uniform(90.0, 100.0, 3000)):  # 10 s of arrivals, window 2 s
        topic = Estimate.TOPIC if rng.random() < 0.7 else YawRate.TOPIC
        latency = float(rng.uniform(1e-3, 9e-3))
        message = Estimate(t=t) if topic == Estimate.TOPIC else YawRate(t=t)
        # _account is what the receive thread calls for each decoded message
        client._account(Received(topic, message, len(arrivals), 0.0, latency), 1, float(t))
        arrivals.append((topic, float(t), latency))
    stats = client.stats()
    recent = [a for a in arrivals if now[0] - a[1] <= window_s]
    for topic in (Estimate.TOPIC, YawRate.TOPIC):
        count = sum(1 for a in recent if a[0] == topic)
        assert stats.rates_hz[topic] == count / window_s
    p50, p99 = np.percentile([a[2] for a in recent], [50, 99])
    assert (stats.latency_p50_s, stats.latency_p99_s) == (p50, p99)
    cheap = client.stats(rates=False)
    assert cheap.rates_hz == {} and np.isnan(cheap.latency_p50_s)
