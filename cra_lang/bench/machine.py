"""The machine-stepping benchmark (issue 2): our compiled tables against pyrewardmachines 1.1.1.

Both sides run the LetterWorld A^N B C^N task: ours compiled from specs/letterworld/anbcn.cra,
theirs the `CountingRewardMachine` in cra_lang.bench.pycrm_anbcn.  Before anything is timed the
two are checked to agree (state, counters, reward, termination) on seeded traces and on every
(configuration, label) pair of the sets that are timed, so the figures compare equal work.

Two figures, each the median of interleaved rounds (cra_lang.bench.timing):
  * scalar transitions/s: `CountingRewardMachine.transition` plus the call of the reward
    function it returns, against `Machine.step`, over the same recorded list of steps;
  * counterfactual outcomes/s for one label over a set of configurations: pycrm's loop over
    U × sample_counter_configurations() (the loop of CrossProduct.generate_counterfactual_
    experience, without building observations) against one `Machine.step_batch`.
pycrm is the optional extra `bench`; it is imported only when the benchmark runs.
"""

from __future__ import annotations

import cProfile
import io
import pstats
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cra_lang.bench.common import (
    ROOT,
    BenchError,
    Say,
    environment,
    load_pycrm,
    quiet,
    ratio,
)
from cra_lang.bench.timing import Progress, interleaved
from cra_lang.machine.machine import Machine

__all__ = ["BenchError", "load_pycrm"]  # re-exported: callers catch the benchmarks' one error

SPEC = ROOT / "specs" / "letterworld" / "anbcn.cra"
SCALAR_TARGET = 5.0
BATCHED_TARGET = 100.0
EXAMPLE_COUNTER_VALUES = 6  # the pycrm example samples counters 0..5


@dataclass(frozen=True)
class Pair:
    """Our machine and pycrm's, with the maps between their states and labels."""

    ours: Machine
    theirs: Any  # AnBCnCountingRewardMachine
    state_map: tuple[int, ...]  # our state id -> pycrm state
    props: tuple[frozenset, ...]  # our label id -> pycrm proposition set

    def theirs_sized(self, counter_values: int) -> Any:
        """A pycrm machine whose sample_counter_configurations() has `counter_values` entries."""
        return type(self.theirs)(num_counter_values=counter_values)


def make_pair(spec: Path = SPEC) -> Pair:
    """Load both machines; BenchError if the spec no longer has the shape the port assumes."""
    from cra_lang.api import load_machine
    from cra_lang.lang.diagnostics import CraError

    mod = load_pycrm()
    if not spec.is_file():
        raise BenchError(f"benchmark spec not found: {spec}")
    try:
        ours = load_machine(spec)
    except CraError as err:
        raise BenchError(f"benchmark spec does not compile: {err}") from None
    theirs = mod.AnBCnCountingRewardMachine()
    expected = {"u0": 0, "u1": 1, "done": theirs.F[0], "fail": theirs.F[0]}
    if set(ours.states) != set(expected) or ours.propositions != ("A", "B", "C"):
        raise BenchError(f"{spec} no longer matches the pycrm port (states {ours.states}, "
                         f"propositions {ours.propositions})")
    state_map = tuple(expected[s] for s in ours.states)
    props = tuple(frozenset(mod.Symbol[p] for p in ours.alphabet.label(i))
                  for i in range(ours.num_labels))
    return Pair(ours, theirs, state_map, props)


# ---------------------------------------------------------------------------------- workloads
def noisy_word(machine: Machine, rng: np.random.Generator) -> list[int]:
    """Labels of one episode: a noisy word of A^N B C^N followed by an idle label.

    N is uniform in 1..10, idle labels are mixed in and now and then a random letter replaces
    the right one (which usually rejects), so every edge of the machine is exercised.
    """
    lab = {p: machine.label_index([p]) for p in ("A", "B", "C")}
    idle = machine.label_index([])
    n = int(rng.integers(1, 11))
    word = [lab["A"]] * n + [lab["B"]] + [lab["C"]] * n + [idle]
    out: list[int] = []
    for letter in word:
        while rng.random() < 0.3:
            out.append(idle)
        out.append(int(rng.integers(machine.num_labels)) if rng.random() < 0.02 else letter)
    return out


def record_steps(machine: Machine, steps: int, seed: int) -> list[tuple[int, tuple[int, ...], int]]:
    """(state, counters, label) before each of `steps` transitions of seeded episodes."""
    rng = np.random.default_rng(seed)
    out: list[tuple[int, tuple[int, ...], int]] = []
    while len(out) < steps:
        u, c = machine.initial()
        for label in noisy_word(machine, rng):
            if machine.terminal[u] or len(out) >= steps:
                break
            out.append((u, c, label))
            u, c, _ = machine.step(u, c, label)
    return out


def config_set(pair: Pair, counter_values: int) -> tuple[np.ndarray, np.ndarray]:
    """Our (states, counters) for pycrm's U × sample_counter_configurations(), same order."""
    inverse = {t: o for o, t in enumerate(pair.state_map)
               if not pair.ours.terminal[o]}
    states = np.repeat([inverse[u] for u in pair.theirs.U], counter_values).astype(np.int64)
    counters = np.tile(np.arange(counter_values, dtype=np.int64), len(pair.theirs.U))
    return states, counters.reshape(-1, 1)


def pycrm_counterfactual(crm: Any, props: frozenset) -> list[tuple]:
    """pycrm's counterfactual loop (CrossProduct.generate_counterfactual_experience, 1.1.1)."""
    out = []
    for u_i in crm.U:
        for c_i in crm.sample_counter_configurations():
            try:
                u_j, c_j, rf_j = crm.transition(u_i, c_i, props)
            except ValueError:
                continue
            r_j = rf_j(None, None, None)
            out.append((u_j, c_j, r_j, u_j in crm.F))
    return out


# ------------------------------------------------------------------------------- verification
def _agree(pair: Pair, ours: tuple, theirs: tuple) -> bool:
    (u, c, r), (tu, tc, trf) = ours, theirs
    return (pair.state_map[u] == tu and tuple(int(x) for x in tc) == c
            and float(trf(None, None, None)) == r
            and bool(pair.ours.terminal[u]) == (tu in pair.theirs.F))


def verify(pair: Pair, traces: int, seed: int, counter_values: int) -> dict[str, int]:
    """Check both machines step alike; BenchError naming the first disagreement."""
    m, crm = pair.ours, pair.theirs
    rng = np.random.default_rng(seed)
    n_steps = 0
    for _ in range(traces):
        u, c = m.initial()
        tu, tc = crm.u_0, crm.c_0
        for label in noisy_word(m, rng):
            if m.terminal[u]:
                break
            ours = m.step(u, c, label)
            theirs = crm.transition(tu, tc, pair.props[label])
            if not _agree(pair, ours, theirs):
                raise BenchError(f"machines disagree: from ({m.states[u]}, {c}) on "
                                 f"{m.alphabet.format(label)} ours gives {ours}, pycrm "
                                 f"{theirs[:2]}")
            u, c = ours[0], ours[1]
            tu, tc = theirs[0], theirs[1]
            n_steps += 1
    # every (configuration, label) pair of the timed sets
    states, counters = config_set(pair, counter_values)
    n_pairs = 0
    for label in range(m.num_labels):
        ns, nc, r, term = m.step_batch(states, counters, label)
        for i in range(states.shape[0]):
            s, cc = int(states[i]), (int(counters[i, 0]),)
            ours = (int(ns[i]), tuple(int(x) for x in nc[i]), float(r[i]))
            theirs = crm.transition(pair.state_map[s], cc, pair.props[label])
            if not _agree(pair, ours, theirs) or bool(term[i]) != (theirs[0] in crm.F):
                raise BenchError(f"batched step disagrees with pycrm at ({m.states[s]}, {cc}) "
                                 f"on {m.alphabet.format(label)}: ours {ours}, pycrm "
                                 f"{theirs[:2]}")
            n_pairs += 1
    return {"trace_steps": n_steps, "configuration_label_pairs": n_pairs}


# ---------------------------------------------------------------------------------- the run
def _scalar_workloads(pair: Pair, work: Sequence[tuple]) -> dict[str, Callable[[], None]]:
    step = pair.ours.step
    transition = pair.theirs.transition
    theirs_work = [(pair.state_map[u], c, pair.props[lab]) for u, c, lab in work]

    def pycrm_scalar() -> None:
        for u, c, props in theirs_work:
            _, _, rf = transition(u, c, props)
            rf(None, None, None)

    def ours_scalar() -> None:
        for u, c, lab in work:
            step(u, c, lab)

    return {"pycrm_scalar": pycrm_scalar, "ours_scalar": ours_scalar}


def _cf_workloads(pair: Pair, tag: str, counter_values: int, label: int
                  ) -> dict[str, Callable[[], object]]:
    crm = pair.theirs_sized(counter_values)
    props = pair.props[label]
    states, counters = config_set(pair, counter_values)
    step_batch = pair.ours.step_batch
    return {f"pycrm_cf_{tag}": lambda: pycrm_counterfactual(crm, props),
            f"ours_cf_{tag}": lambda: step_batch(states, counters, label)}


def run_benchmark(repeats: int = 7, min_time: float = 0.2, steps: int = 10_000,
                  configs: int = 10_000, label: str = "C", seed: int = 0,
                  verify_traces: int = 200, say: Say = quiet,
                  on_round: Progress | None = None) -> dict[str, object]:
    """Verify, then time scalar and counterfactual stepping; a JSON-ready dict of figures."""
    if repeats < 1 or steps < 1 or configs < 2 or min_time <= 0:
        raise BenchError("repeats and steps must be >= 1, configs >= 2, min-time > 0")
    say("machine: verifying both machines agree")
    pair = make_pair()
    m = pair.ours
    try:
        label_id = m.alphabet.parse_token(label)
    except ValueError as err:
        raise BenchError(f"--label {label!r}: {err}") from None
    large_values = max(1, configs // len(pair.theirs.U))
    checked = verify(pair, verify_traces, seed + 1, max(EXAMPLE_COUNTER_VALUES, 64))
    # the timed large set is checked too, on the timed label, by comparing whole outcomes
    _check_cf(pair, large_values, label_id)

    work = record_steps(m, steps, seed)
    workloads = _scalar_workloads(pair, work)
    workloads |= _cf_workloads(pair, "example", EXAMPLE_COUNTER_VALUES, label_id)
    workloads |= _cf_workloads(pair, "large", large_values, label_id)
    say("machine: calibrating")
    t = interleaved(workloads, repeats, min_time, on_round)

    n_example = EXAMPLE_COUNTER_VALUES * len(pair.theirs.U)
    n_large = large_values * len(pair.theirs.U)
    scalar = {"steps": len(work),
              "pycrm_transitions_per_s": len(work) / t["pycrm_scalar"].median,
              "ours_transitions_per_s": len(work) / t["ours_scalar"].median,
              **ratio(t["pycrm_scalar"], t["ours_scalar"]), "target": SCALAR_TARGET}
    scalar["meets_target"] = scalar["ratio"] >= SCALAR_TARGET

    def cf(tag: str, n: int) -> dict[str, object]:
        slow, fast = t[f"pycrm_cf_{tag}"], t[f"ours_cf_{tag}"]
        return {"configurations": n, "pycrm_outcomes_per_s": n / slow.median,
                "ours_outcomes_per_s": n / fast.median, **ratio(slow, fast)}

    example, large = cf("example", n_example), cf("large", n_large)
    # pycrm's rate barely depends on the set size; ours grows with it (one numpy call)
    cross = large["ours_outcomes_per_s"] / example["pycrm_outcomes_per_s"]
    counterfactual = {"label": m.alphabet.format(label_id), "example_set": example,
                      "large_set": large, "ours_large_vs_pycrm_example": cross,
                      "target": BATCHED_TARGET,
                      "meets_target": large["ratio"] >= BATCHED_TARGET}
    return {"benchmark": "machine", "spec": str(SPEC.relative_to(ROOT)),
            "repeats": repeats, "min_time_s": min_time, "seed": seed,
            "verified": checked | {"large_set_outcomes": n_large},
            "scalar": scalar, "counterfactual": counterfactual,
            "samples_s_per_call": {k: list(v.samples) for k, v in t.items()},
            "calls_per_sample": {k: v.number for k, v in t.items()},
            "environment": environment()}


def _check_cf(pair: Pair, counter_values: int, label: int) -> None:
    crm = pair.theirs_sized(counter_values)
    theirs = pycrm_counterfactual(crm, pair.props[label])
    states, counters = config_set(pair, counter_values)
    ns, nc, r, term = pair.ours.step_batch(states, counters, label)
    ours = [(pair.state_map[int(a)], (int(b[0]),), float(x), bool(d))
            for a, b, x, d in zip(ns, nc, r, term, strict=True)]
    mapped = [(u, tuple(int(x) for x in c), float(rr), d) for u, c, rr, d in theirs]
    if ours != mapped:
        first = next(i for i, (a, b) in enumerate(zip(ours, mapped, strict=False)) if a != b)
        raise BenchError(f"counterfactual outcomes differ at configuration {first}: "
                         f"ours {ours[first]}, pycrm {mapped[first]}")


def profile_scalar(steps: int = 10_000, rounds: int = 20, seed: int = 0, top: int = 12) -> str:
    """cProfile of our scalar step over the benchmark's workload: where the time goes."""
    m = make_pair().ours
    work = record_steps(m, steps, seed)
    step = m.step
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(rounds):
        for u, c, lab in work:
            step(u, c, lab)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).strip_dirs().sort_stats("tottime").print_stats(top)
    return out.getvalue()


def format_report(res: dict[str, Any]) -> str:
    """A short human-readable summary of `run_benchmark`'s dict."""
    s, cf = res["scalar"], res["counterfactual"]
    ex, lg = cf["example_set"], cf["large_set"]

    def mark(ok: bool) -> str:
        return "meets" if ok else "MISSES"

    lines = [
        f"machine benchmark: {res['spec']} vs pyrewardmachines "
        f"{res['environment']['pyrewardmachines']} (median of {res['repeats']} interleaved "
        f"rounds)",
        f"verified: {res['verified']['trace_steps']} trace steps, "
        f"{res['verified']['configuration_label_pairs']} (configuration, label) pairs, "
        f"{res['verified']['large_set_outcomes']} large-set outcomes agree",
        f"scalar step       pycrm {s['pycrm_transitions_per_s']:>14,.0f}/s   ours "
        f"{s['ours_transitions_per_s']:>14,.0f}/s   x{s['ratio']:.1f} "
        f"[{s['ratio_min']:.1f}..{s['ratio_max']:.1f}]  ({mark(s['meets_target'])} "
        f"x{s['target']:g})",
        f"counterfactual {ex['configurations']:>6} pycrm {ex['pycrm_outcomes_per_s']:>11,.0f}/s"
        f"   ours {ex['ours_outcomes_per_s']:>14,.0f}/s   x{ex['ratio']:.1f} "
        f"[{ex['ratio_min']:.1f}..{ex['ratio_max']:.1f}]",
        f"counterfactual {lg['configurations']:>6} pycrm {lg['pycrm_outcomes_per_s']:>11,.0f}/s"
        f"   ours {lg['ours_outcomes_per_s']:>14,.0f}/s   x{lg['ratio']:.1f} "
        f"[{lg['ratio_min']:.1f}..{lg['ratio_max']:.1f}]  ({mark(cf['meets_target'])} "
        f"x{cf['target']:g})",
        f"ours on {lg['configurations']} vs pycrm on {ex['configurations']} "
        f"(outcomes/s): x{cf['ours_large_vs_pycrm_example']:.1f}",
    ]
    return "\n".join(lines)
