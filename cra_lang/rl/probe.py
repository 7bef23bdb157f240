"""The labelling probe: a random policy in the environment, the spec's machine stepped along.

Most "it learns nothing" failures of a new task are a labelling mistake (a proposition the
function never reports, or reports all the time), not a learning one.  `probe` runs uniformly
random actions for a number of steps and counts, per proposition, the steps on which it held;
per machine state, the episodes that reached it; and which of the propositions the task needs
(`analysis.needs`) never held.  `cra probe` prints the whole report; `cra train` runs a short
probe before any seed (`brief` is its one line).

The environment is any labelled env (`info["labels"]` after each step: the shipped worlds and
`LabelledGym`); a user's labelling function is checked on every step as in training, so a
contract violation is a `LabellingError` naming the step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from cra_lang.analysis.needs import needed_propositions
from cra_lang.machine.machine import Machine
from cra_lang.rl.labels import LabelReader

EPISODE_CAP = 10_000
"""Steps after which a probe episode is cut when the environment never ends one itself."""


@dataclass(frozen=True)
class ProbeReport:
    """What a random policy saw: counts over `steps` environment steps."""

    env: str
    steps: int
    episodes: int  # episodes started (the last one may be unfinished)
    held: dict[str, int]  # proposition -> steps on which it held
    reached: dict[str, int]  # machine state -> episodes that reached it
    needed: tuple[str, ...]  # propositions no accepting state is reachable without
    successes: int = 0  # episodes the task machine judged a success
    extra: dict[str, int] = field(default_factory=dict)  # reported, but not in the spec
    users_labelling: bool = True  # False for a shipped world's own labels: `brief` warns less

    @property
    def never_held(self) -> tuple[str, ...]:
        """The needed propositions that never held: the likely labelling mistake."""
        return tuple(p for p in self.needed if not self.held.get(p))

    def brief(self, probe_command: str | None = None) -> list[str]:
        """`cra train`'s lines: one summary line, and, for a user's labelling function, a
        warning when a needed proposition never held (with the command that looks longer;
        a shipped world's labels are tested, and random walks rarely finish its tasks)."""
        held = ", ".join(f"{p} {'held ' if i == 0 else ''}on {n:,}"
                         for i, (p, n) in enumerate(self.held.items()))
        states = ", ".join(s for s, n in self.reached.items() if n)
        lines = [f"probe: {self.steps:,} random steps of {self.env} before training: "
                 f"{held or 'no propositions'}; states reached: {states}"]
        if self.never_held and self.users_labelling:
            look = f" ({probe_command} --steps 20000 looks longer)" if probe_command else ""
            lines.append(f"warning: {', '.join(self.never_held)} never held in "
                         f"{self.steps:,} random steps, and the task cannot be completed "
                         f"without {_them(self.never_held)}: if a random policy should meet "
                         f"{_them(self.never_held)}, check the labelling{look}")
        return lines

    def table(self) -> str:
        """`cra probe`'s report."""
        out = [f"{self.env}: {self.steps:,} random steps, {self.episodes:,} episode(s), "
               f"{self.successes:,} successful"]
        width = max([len("proposition"), *map(len, self.held), *map(len, self.extra)])
        out.append(f"  {'proposition':<{width}}  {'steps held':>10}  {'share':>7}  needed")
        for p, n in self.held.items():
            need = "yes" if p in self.needed else ""
            out.append(f"  {p:<{width}}  {n:>10,}  {n / max(self.steps, 1):>7.1%}  {need}")
        for p, n in self.extra.items():
            out.append(f"  {p:<{width}}  {n:>10,}  {n / max(self.steps, 1):>7.1%}  "
                       f"(not in the spec)")
        width = max(len("state"), *map(len, self.reached))
        out.append(f"  {'state':<{width}}  {'episodes reaching it':>20}")
        out += [f"  {s:<{width}}  {n:>20,}" for s, n in self.reached.items()]
        if self.never_held:
            out.append(f"never held: {', '.join(self.never_held)}; no accepting state is "
                       f"reachable without {_them(self.never_held)}: check the labelling "
                       f"function, or probe longer (--steps)")
        elif self.needed:
            out.append(f"every proposition the task needs ({', '.join(self.needed)}) held at "
                       f"least once")
        return "\n".join(out)

    def to_dict(self) -> dict[str, Any]:
        return {"env": self.env, "steps": self.steps, "episodes": self.episodes,
                "successes": self.successes, "held": self.held, "not_in_spec": self.extra,
                "reached": self.reached, "needed": list(self.needed),
                "never_held": list(self.never_held)}


def _them(props: tuple[str, ...]) -> str:
    return "it" if len(props) == 1 else "them"


def probe(env: Any, machine: Machine, steps: int, seed: int = 0, name: str = "the env",
          until_held: int | None = None) -> ProbeReport:
    """Random actions in `env` for `steps` steps (or, with `until_held`, on up to that many
    while a needed proposition has not held), the machine stepped on the labels."""
    needed = needed_propositions(machine)
    read = LabelReader(machine)
    known = set(machine.propositions)
    held = dict.fromkeys(machine.propositions, 0)
    extra: dict[str, int] = {}
    reached = dict.fromkeys(machine.states, 0)
    env.action_space.seed(seed)
    limit = max(steps, until_held or 0)
    t = episodes = successes = 0
    while t < limit and (t < steps or any(not held[p] for p in needed)):
        env.reset(seed=seed + episodes)
        episodes += 1
        u, c = machine.initial()
        seen, ret, length = {u}, 0.0, 0
        while t < limit:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            t += 1
            length += 1
            labels = info.get("labels", ())
            for p in labels:
                if p in known:
                    held[p] += 1
                else:
                    extra[p] = extra.get(p, 0) + 1
            u, c, r = machine.step(u, c, read(labels), info.get("features"))
            ret += r
            seen.add(u)
            if terminated or truncated or machine.terminal[u] or length >= EPISODE_CAP:
                successes += bool(machine.succeeded(u, ret))
                break
        for s in seen:
            reached[machine.states[s]] += 1
    return ProbeReport(name, t, episodes, held, reached, needed, successes, extra)


__all__ = ["EPISODE_CAP", "ProbeReport", "probe"]
