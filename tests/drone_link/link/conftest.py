"""Fixtures of the link tests."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from link_test_helpers import RawSender

from drone_link.link.endpoints import Endpoints


@pytest.fixture
def raw_sender_factory() -> Iterator[Callable[..., RawSender]]:
    made: list[RawSender] = []

    def make(endpoints: Endpoints, sender: int = 77) -> RawSender:
        made.append(RawSender(endpoints, sender))
        return made[-1]

    yield make
    for sender in made:
        sender.close()
