"""Fault models: motion delays and radio link loss, each drawing from its own seeded stream.

A world owns a `FaultInjector` and asks it, every control step, which links break and come
back before the step (`links`) and which robots are held by a motion delay during it
(`delays`). Every fault is also returned as a `FaultEvent`, which the world passes on in its
observations and the metrics record. The models (`uncertainty` keys of a scenario):

- delays, `model = "paper"`: each step every robot ignores its command with probability f_m
  (one step each) — the paper's model and the default;
- delays, `model = "bernoulli"` / `"poisson"`: delay events start on each robot with
  probability `delay_p` per step (Bernoulli), or arrive as a Poisson process of rate `delay_p`
  per robot per step; each lasts `delay_duration` steps: "uniform" integers in
  [`delay_min`, `delay_max`] or "gaussian" (`delay_mean`, `delay_sd`, rounded, at least 1); an
  event on a robot already delayed adds its duration;
- links, `link_model = "paper"`: each step one connected robot loses its link (none at level 0,
  where f_m = 0 and f_c = 1) and every disconnected robot regains it with probability f_c;
- links, `link_model = "per_robot"`: each connected robot loses its link with probability
  `link_p` per step; reconnection as in the paper's model.

Within a step the draws are: reconnections (offline robots in id order), then losses; delays.
"""

from __future__ import annotations

import numpy as np

from whsumo.config import UncertaintyConfig
from whsumo.plan.contract import DELAY, LINK_BACK, LINK_LOST, FaultEvent


class PaperDelays:
    """Each robot ignores its command with probability `fm` per step, for that step."""

    def __init__(self, fm: float, rng: np.random.Generator) -> None:
        self.fm = fm
        self.rng = rng

    def draw(self, step: int, n: int) -> tuple[np.ndarray, list[FaultEvent]]:
        delayed = self.rng.random(n) < self.fm
        return delayed, [FaultEvent(step, r, DELAY, 1) for r in np.flatnonzero(delayed).tolist()]


class EventDelays:
    """Delay events of random duration (Bernoulli or Poisson arrivals; module doc)."""

    def __init__(self, config: UncertaintyConfig, n: int, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.remaining = np.zeros(n, dtype=np.int64)

    def draw(self, step: int, n: int) -> tuple[np.ndarray, list[FaultEvent]]:
        config, rng = self.config, self.rng
        if config.model == "poisson":
            counts = rng.poisson(config.delay_p, n)
        else:
            counts = (rng.random(n) < config.delay_p).astype(np.int64)
        events = []
        for robot in np.flatnonzero(counts).tolist():
            for _ in range(int(counts[robot])):
                duration = self._duration()
                self.remaining[robot] += duration
                events.append(FaultEvent(step, robot, DELAY, duration))
        delayed = self.remaining > 0
        self.remaining[delayed] -= 1
        return delayed, events

    def _duration(self) -> int:
        config = self.config
        if config.delay_duration == "gaussian":
            return max(1, int(round(self.rng.normal(config.delay_mean, config.delay_sd))))
        return int(self.rng.integers(config.delay_min, config.delay_max + 1))


class PaperLinkLoss:
    """One connected robot per step loses its link; each disconnected one regains it with
    probability `fc` (`active` false: no link is ever lost, the paper's level 0)."""

    def __init__(self, fc: float, active: bool, rng: np.random.Generator) -> None:
        self.fc = fc
        self.active = active
        self.rng = rng

    def draw(self, step: int, connected: list[bool]) -> list[FaultEvent]:
        events = _reconnections(step, connected, self.fc, self.rng)
        online = [r for r, c in enumerate(connected) if c]
        if online and self.active:
            robot = online[int(self.rng.integers(len(online)))]
            connected[robot] = False
            events.append(FaultEvent(step, robot, LINK_LOST))
        return events


class PerRobotLinkLoss:
    """Each connected robot loses its link with probability `p` per step; each disconnected
    one regains it with probability `fc`."""

    def __init__(self, p: float, fc: float, rng: np.random.Generator) -> None:
        self.p = p
        self.fc = fc
        self.rng = rng

    def draw(self, step: int, connected: list[bool]) -> list[FaultEvent]:
        events = _reconnections(step, connected, self.fc, self.rng)
        online = [r for r, c in enumerate(connected) if c]
        if online:
            lost = self.rng.random(len(online)) < self.p
            for robot, gone in zip(online, lost.tolist(), strict=True):
                if gone:
                    connected[robot] = False
                    events.append(FaultEvent(step, robot, LINK_LOST))
        return events


def _reconnections(
    step: int, connected: list[bool], fc: float, rng: np.random.Generator
) -> list[FaultEvent]:
    """Every disconnected robot, in id order, regains its link with probability `fc`."""
    offline = [r for r, c in enumerate(connected) if not c]
    events = []
    if offline:
        back = rng.random(len(offline)) < fc
        for robot, ok in zip(offline, back.tolist(), strict=True):
            if ok:
                connected[robot] = True
                events.append(FaultEvent(step, robot, LINK_BACK))
    return events


class FaultInjector:
    """A world's faults: its robots' radio links (`connected`) and the two fault models."""

    def __init__(self, n: int, delays, links) -> None:
        self.n = n
        self.connected = [True] * n
        self.delay_model = delays
        self.link_model = links

    def links(self, step: int) -> list[FaultEvent]:
        """Links lost and regained before `step` is planned; updates `connected`."""
        return self.link_model.draw(step, self.connected)

    def delays(self, step: int) -> tuple[np.ndarray, list[FaultEvent]]:
        """Which robots a motion delay holds during `step`."""
        return self.delay_model.draw(step, self.n)


def fault_injector(
    config: UncertaintyConfig, n: int, delay_rng: np.random.Generator, link_rng: np.random.Generator
) -> FaultInjector:
    """The fault models a scenario's `[uncertainty]` table selects, on their own streams."""
    fm, fc = config.rates
    if config.model == "paper":
        delays: PaperDelays | EventDelays = PaperDelays(fm, delay_rng)
    else:
        delays = EventDelays(config, n, delay_rng)
    if config.link_model == "per_robot":
        links: PerRobotLinkLoss | PaperLinkLoss = PerRobotLinkLoss(config.link_p, fc, link_rng)
    else:
        links = PaperLinkLoss(fc, active=fm > 0 or fc < 1.0, rng=link_rng)
    return FaultInjector(n, delays, links)
