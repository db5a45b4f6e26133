"""Parsing --link-delay and the in-order impaired queue."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.link.impairment import ImpairedQueue, ImpairmentError, LinkImpairment


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("300", LinkImpairment(0.3, 0.0, 0.0)),
        ("300,60", LinkImpairment(0.3, 0.06, 0.0)),
        (" 300, 60, 2 ", LinkImpairment(0.3, 0.06, 0.02)),
        ("0", LinkImpairment()),
    ],
)
def test_parse(text: str, expected: LinkImpairment) -> None:
    assert LinkImpairment.parse(text) == expected


@pytest.mark.parametrize(
    "text", ["", "a", "300,", "1,2,3,4", "-5", "nan", "inf", "300,-1", "300,60,100", "20000"]
)
def test_bad_values_give_one_line(text: str) -> None:
    with pytest.raises(ImpairmentError) as info:
        LinkImpairment.parse(text)
    assert "\n" not in str(info.value)


def test_queue_keeps_order_and_never_releases_early() -> None:
    queue: ImpairedQueue[int] = ImpairedQueue(LinkImpairment(0.1, 0.05, 0.0), seed=1)
    arrivals = np.arange(1000) * 0.001
    for k, t in enumerate(arrivals):
        queue.push(k, float(t))
    assert queue.pop_due(0.0999) == []
    released: list[tuple[float, int]] = []
    t = 0.0
    while len(queue):
        t += 0.0005
        released += [(t, k) for k in queue.pop_due(t)]
    order = [k for _, k in released]
    assert order == sorted(order) == list(range(1000))
    assert all(t_out >= arrivals[k] for t_out, k in released)
    delays = np.array([t_out - arrivals[k] for t_out, k in released])
    assert np.median(delays) > 0.1  # in order: a late message holds the ones behind it


def test_loss_rate_and_mean_delay() -> None:
    n = 20000
    queue: ImpairedQueue[int] = ImpairedQueue(LinkImpairment(0.2, 0.0, 0.05), seed=2)
    for k in range(n):
        queue.push(k, 0.0)
    assert queue.pop_due(0.1999) == []
    kept = queue.pop_due(0.2)
    sigma = (n * 0.05 * 0.95) ** 0.5
    assert abs(queue.lost - n * 0.05) < 5 * sigma
    assert len(kept) + queue.lost == n
