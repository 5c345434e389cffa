"""StageClock: the stage running, each stage's seconds, a stage timed on a thread reported like the others."""

from __future__ import annotations

import threading
import time

from flatscan.clock import StageClock, timed


class Calls(list):
    def __call__(self, name):
        self.append(("stage", name))

    def done(self, name, seconds):
        self.append(("done", name, seconds))


def test_a_stage_timed_on_a_thread_is_recorded_and_reported_with_its_own_seconds():
    calls = Calls()
    clock = StageClock(calls)
    clock.start("metrics")
    out = {}
    worker = threading.Thread(target=lambda: out.update(r=timed(time.sleep, 0.05)))
    worker.start()
    clock.stop()
    worker.join()
    value, seconds = out["r"]
    clock.record("texture", seconds)
    assert value is None and 0.05 <= seconds < 5
    assert calls[0] == ("stage", "metrics") and calls[1] == ("done", "texture", seconds)
    assert clock.seconds["texture"] == seconds and clock.seconds["metrics"] < seconds
    assert clock.stage == "metrics" and clock.total() >= seconds


def test_record_without_a_done_method_only_records():
    clock = StageClock(lambda name: None)
    clock.record("texture", 1.5)
    assert clock.seconds == {"texture": 1.5}
