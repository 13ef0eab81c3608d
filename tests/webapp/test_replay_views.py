"""The replay pages' places: a GET that never connects holds one for a few seconds only, one
address cannot take them all, and a refusal says why (webapp/replay/views.py, on a clock of
the test's own: no viser server is started until a token is claimed)."""

from __future__ import annotations

import pytest

from webapp.replay.views import FORGET_S, PENDING_S, ReplayViews, TooManyViews


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock():
    return Clock()


@pytest.fixture
def views(clock):
    v = ReplayViews(lambda client, state, view: None, cap=5, per_address=3, clock=clock)
    yield v
    v.close()


def test_a_get_that_never_connects_holds_its_place_a_few_seconds_only(views, clock):
    for _ in range(3):
        views.open({"a": "x"}, "10.0.0.1")
    with pytest.raises(TooManyViews) as refused:
        views.open({}, "10.0.0.1")
    assert refused.value.status == 429 and "from your address" in str(refused.value)
    clock.now += PENDING_S + 0.1
    assert views.open_count == 0
    views.open({}, "10.0.0.1")  # the unconnected ones hold nothing now


def test_one_address_cannot_keep_the_others_out_and_the_server_says_when_it_is_full(views):
    for _ in range(3):
        views.open({}, "10.0.0.1")
    with pytest.raises(TooManyViews):
        views.open({}, "10.0.0.1")
    views.open({}, "10.0.0.2")
    views.open({}, "10.0.0.3")
    with pytest.raises(TooManyViews) as full:
        views.open({}, "10.0.0.4")
    assert full.value.status == 503 and "the server has 5 replay pages open" in str(full.value)


def test_a_token_is_claimed_once_and_a_slow_page_may_still_claim_it_if_there_is_room(views, clock):
    token = views.open({"a": "x", "t": 1.0}, "10.0.0.1")
    assert views.port(token) and views.port(token) is None  # a second socket on it gets no scene
    slow = views.open({}, "10.0.0.1")
    clock.now += PENDING_S + 1.0
    assert views.port(slow)  # its network was slow: there was room, it opens
    gone = views.open({}, "10.0.0.1")
    clock.now += FORGET_S + 1.0
    assert views.port(gone) is None and gone not in views._views
    assert views.port("made-up") is None


def test_a_late_claim_with_no_room_left_is_refused_with_the_reason(views, clock):
    late = views.open({}, "10.0.0.1")
    clock.now += PENDING_S + 1.0
    held = [views.open({}, "10.0.0.1") for _ in range(3)]
    with pytest.raises(TooManyViews) as refused:
        views.port(late)
    assert refused.value.status == 429 and len(held) == 3
