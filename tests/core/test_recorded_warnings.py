"""aquarom.errors.recording_warnings / recorded_warnings: the one warning recorder of the sweep evaluators.

Recorded per thread: the chunks of a ``threads`` executor record at once, and each must keep exactly its
own points' warnings (``warnings.catch_warnings`` swaps process-wide state, so two threads using it lose
warnings or swap them); a warning raised outside any recording is shown as before, and the warnings state
is restored when the last recording ends.
"""

from __future__ import annotations

import threading
import warnings

import pytest

from aquarom.errors import (
    AquaromDeprecationWarning,
    PhysicalLimitWarning,
    recorded_warnings,
    recording_warnings,
)

LIMIT = "aquarom.errors.PhysicalLimitWarning"


def _state() -> tuple[object, list[object]]:
    return warnings.showwarning, list(warnings.filters)


def _warn(text: str, category: type[Warning] = PhysicalLimitWarning) -> str:
    warnings.warn(text, category, stacklevel=2)
    return text


def test_a_recorded_warning_is_captured_with_its_category_and_message_and_not_shown():
    before = _state()
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("default")  # a repeat at the same line would be shown once only
        value, recs = recorded_warnings(_warn, "over the bearing limit")
        value2, recs2 = recorded_warnings(_warn, "over the bearing limit")  # recorded again: "always"
        _, recs3 = recorded_warnings(lambda: [_warn("old", AquaromDeprecationWarning), _warn("old")])
    assert value == value2 == "over the bearing limit"
    assert recs == recs2 == [{"category": LIMIT, "message": "over the bearing limit"}]
    assert recs3 == [  # in the order raised, each category with its own message
        {"category": "aquarom.errors.AquaromDeprecationWarning", "message": "old"},
        {"category": LIMIT, "message": "old"},
    ]
    assert shown == []
    assert _state() == before


def test_a_repeat_is_recorded_once_and_an_ignore_filter_does_not_hide_it():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with recording_warnings() as log:
            for _ in range(3):
                _warn("same")
            _warn("other")
    assert log == [{"category": LIMIT, "message": "same"}, {"category": LIMIT, "message": "other"}]


def test_two_threads_recording_at_once_each_keep_exactly_their_own_warnings():
    """The real failure of a ``catch_warnings`` recorder: both threads' warnings land in one record."""
    before = _state()
    both = threading.Barrier(2, timeout=30)
    records: dict[int, list[dict[str, str]]] = {}
    errors: list[BaseException] = []

    def call(k: int) -> None:
        both.wait()  # both recording now
        for j in range(4):
            _warn(f"thread {k} warning {j}")
            both.wait()  # the other thread warns between two of ours

    def work(k: int) -> None:
        try:
            _, records[k] = recorded_warnings(call, k)
        except BaseException as exc:  # a broken barrier: fail the test, not hang it
            errors.append(exc)
            both.abort()

    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
    assert not errors, errors
    for k in (0, 1):
        assert records[k] == [{"category": LIMIT, "message": f"thread {k} warning {j}"} for j in range(4)], records
    assert [str(w.message) for w in shown] == []  # none shown, none lost to the caller's display
    assert _state() == before


def test_a_thread_that_is_not_recording_is_shown_its_warnings_meanwhile():
    inside, done = threading.Event(), threading.Event()

    def call() -> None:
        inside.set()
        assert done.wait(30)
        _warn("recorded")

    out: dict[str, list[dict[str, str]]] = {}
    worker = threading.Thread(target=lambda: out.setdefault("log", recorded_warnings(call)[1]))
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        worker.start()
        assert inside.wait(30)
        _warn("shown")  # this thread records nothing: its own display, not the worker's record
        done.set()
        worker.join(60)
    assert [str(w.message) for w in shown] == ["shown"]
    assert out["log"] == [{"category": LIMIT, "message": "recorded"}]


def test_a_nested_recording_keeps_its_own_warnings_and_the_outer_one_the_rest():
    with recording_warnings() as outer:
        _warn("before")
        _, inner = recorded_warnings(_warn, "inner")
        _warn("after")
    assert inner == [{"category": LIMIT, "message": "inner"}]
    assert outer == [{"category": LIMIT, "message": "before"}, {"category": LIMIT, "message": "after"}]


def test_after_the_recordings_a_warning_reaches_the_normal_machinery_again():
    before = _state()

    def fail() -> None:
        _warn("then a failure")
        raise RuntimeError("boom")

    recorded_warnings(_warn, "recorded")
    with pytest.raises(RuntimeError, match="boom"):  # a failing call ends its recording too
        recorded_warnings(fail)
    assert _state() == before  # filters and showwarning restored
    with pytest.warns(PhysicalLimitWarning, match="after the recordings"):
        _warn("after the recordings")
    with warnings.catch_warnings():  # and the filters act again: an error filter raises
        warnings.simplefilter("error", PhysicalLimitWarning)
        with pytest.raises(PhysicalLimitWarning):
            _warn("an error now")
