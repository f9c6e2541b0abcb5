"""Case runners for the campaign machinery's tests: records like sfxeh.running.injection's, made up from
(seed, index) alone, so the scheduling, resuming and retrying are tested without the closed loop
(the closed loop's own campaign tests run the real runner)."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

CAUSES = [
    {"type": "environmental_change", "sensors": ["bw_camera"], "precondition": "light_intensity"},
    {"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None},
    {"type": "sensor_malfunction", "sensors": ["color_camera"], "precondition": None},
]
ERRANT = {"type": "errant_expectation", "sensors": [], "precondition": None}


def fake_record(seed: int, index: int, method: str) -> dict[str, Any]:
    rng = random.Random(seed * 1_000_003 + index)
    chosen = rng.sample(range(len(CAUSES)), rng.randint(0, 2))
    faults = [{"id": f"fault{i}", "cause": CAUSES[i], "params": {"x": rng.random()}}
              for i in sorted(chosen)]
    failed = bool(faults) and rng.random() < 0.8 or (not faults and rng.random() < 0.1)
    causes: list[dict[str, Any]] = []
    if failed:
        truth = [f["cause"] for f in faults]
        if method == "paper" and any(c["type"] == "environmental_change" for c in truth):
            truth = [c for c in truth if c["type"] == "environmental_change"]
        causes = [c for c in truth if rng.random() < 0.85] or [ERRANT]
    return {"index": index, "seed": seed, "method": method, "base": "lights_on",
            "truth": True, "faults": faults, "failed": failed,
            "failure": {"kind": "high_conflict"} if failed else None,
            "masked": bool(faults) and not failed, "causes": causes,
            "recovery": "prune" if failed else None, "resumed": None,
            "correct_side": rng.random() < 0.9, "tests": rng.randint(1, 4) if failed else 0,
            "handling_ms": rng.random() * 10, "error": None}


class FakeRunner:
    def __init__(self, knowledge: str, faults: str | None = None, method: str = "sfxeh") -> None:
        self.method = method

    def run(self, seed: int, index: int) -> dict[str, Any]:
        return fake_record(seed, index, self.method)


class DyingRunner(FakeRunner):
    """Kills its worker process at case 3 the first time (a marker file in $FAKE_MARKS says
    it did), and at case 7 every time."""

    def run(self, seed: int, index: int) -> dict[str, Any]:
        marks = Path(os.environ["FAKE_MARKS"])
        if index == 3 and self.method == "sfxeh":
            mark = marks / "died-at-3"
            if not mark.exists():
                mark.write_text("x")
                os._exit(9)
        if index == 7 and os.environ.get("FAKE_POISON"):
            os._exit(9)
        with open(marks / f"ran-{os.getpid()}", "a") as log:
            log.write(f"{index} {self.method}\n")
        return super().run(seed, index)


class InterruptingRunner(FakeRunner):
    """Raises KeyboardInterrupt (as Ctrl-C would) at case $FAKE_STOP_AT, serially."""

    def run(self, seed: int, index: int) -> dict[str, Any]:
        if index == int(os.environ.get("FAKE_STOP_AT", "-1")):
            raise KeyboardInterrupt
        return super().run(seed, index)


class OverrunningRunner(FakeRunner):
    """A time budget of kind ``kind`` (a key of a record's ``overruns``) runs out the first
    ``overruns`` times it is given a case: its record says so in ``overruns`` alone (an
    injector's also as the injection error it is), never in words the campaign could read."""

    def __init__(self, knowledge: str, faults: str | None = None, method: str = "sfxeh",
                 overruns: int = 1, kind: str = "injector") -> None:
        super().__init__(knowledge, faults, method)
        self.overruns = overruns
        self.kind = kind
        self.calls = 0

    def run(self, seed: int, index: int) -> dict[str, Any]:
        self.calls += 1
        record = super().run(seed, index)
        record["overruns"] = {}
        if self.calls <= self.overruns:
            names = {"injector": ["dim_lights"], "extractor": ["bw_camera"],
                     "tests": ["challenge:light_intensity"], "deadline": True}
            record["overruns"] = {self.kind: names[self.kind]}
            if self.kind == "injector":
                record["error"] = {"kind": "injection", "reason": "it took too long"}
        return record
