"""One DQN gradient step of K networks, four ways (`cra bench deep -- --kernels`).

Same work in each: K MLPs (20 -> 64 -> 64 -> 5, CDQN's product observation on PuckWorld),
batch 96, TD target from a target network, Huber loss, per-seed clipping, Adam.

* manual: `StackedQ.update` (batched matmuls, hand-written backward, flat Adam);
* autograd: the same stacked tensors, loss.backward() and torch.optim.Adam;
* vmap: `torch.func.stack_module_state` + `vmap(grad(functional_call))`;
* modules: K separate nn.Sequential + Adam + clip_grad_norm_ (what K SB3 runs do);
* manual+compile: `torch.compile` of the manual step (timed after warm-up; compile time
  reported apart).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import Any

D, H, A, B = 20, 64, 5, 96


def _batch(k: int, device: Any):
    import torch

    g = torch.Generator().manual_seed(0)
    return [t.to(device) for t in (torch.rand(k, B, D, generator=g),
                                   torch.randint(0, A, (k, B), generator=g),
                                   torch.randn(k, B, generator=g),
                                   torch.rand(k, B, D, generator=g), torch.zeros(k, B))]


def manual(k: int, device: Any) -> Callable[[], None]:
    from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params

    lay = Layout((D, H, H, A))
    q = StackedQ(lay, init_params(lay, list(range(k))), UpdateConfig(), device)
    b = _batch(k, device)
    return lambda: q.update(*b)


def compiled(k: int, device: Any) -> Callable[[], None]:
    import torch

    from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params

    lay = Layout((D, H, H, A))
    q = StackedQ(lay, init_params(lay, list(range(k))), UpdateConfig(), device)
    b = _batch(k, device)
    step = torch.compile(q.update)
    return lambda: step(*b)


def autograd(k: int, device: Any) -> Callable[[], None]:
    import torch

    from cra_lang.rl.deep.stacked import Layout, StackedQ, init_params

    lay = Layout((D, H, H, A))
    p = init_params(lay, list(range(k))).to(device).requires_grad_()
    tp = p.detach().clone()
    opt = torch.optim.Adam([p], lr=1e-4)
    o, a, r, no, d = _batch(k, device)

    def step() -> None:
        with torch.no_grad():
            y = r + (1 - d) * 0.99 * StackedQ.forward(lay.views(tp), no).amax(2)
        q = StackedQ.forward(lay.views(p), o).gather(2, a[..., None])[..., 0]
        loss = torch.nn.functional.smooth_l1_loss(q, y, reduction="none").mean(1).sum()
        opt.zero_grad()
        loss.backward()
        n = p.grad.norm(dim=1, keepdim=True)
        p.grad.mul_((10 / (n + 1e-6)).clamp(max=1))
        opt.step()
    return step


def _mlp():
    import torch

    return torch.nn.Sequential(torch.nn.Linear(D, H), torch.nn.ReLU(), torch.nn.Linear(H, H),
                               torch.nn.ReLU(), torch.nn.Linear(H, A))


def vmap(k: int, device: Any) -> Callable[[], None]:
    import torch
    from torch.func import functional_call, grad, stack_module_state
    from torch.func import vmap as fvmap

    nets = [_mlp().to(device) for _ in range(k)]
    params, _ = stack_module_state(nets)
    target = {n: v.detach().clone() for n, v in params.items()}
    base = copy.deepcopy(nets[0]).to("meta")
    opt = torch.optim.Adam(list(params.values()), lr=1e-4)
    b = _batch(k, device)

    def loss(p, o, a, r, no, d, tp):
        y = r + (1 - d) * 0.99 * functional_call(base, tp, (no,)).amax(1)
        q = functional_call(base, p, (o,)).gather(1, a[:, None])[:, 0]
        return torch.nn.functional.smooth_l1_loss(q, y.detach())

    g = fvmap(grad(loss))

    def step() -> None:
        grads = g(params, *b, target)
        norm = torch.stack([x.flatten(1).norm(dim=1) for x in grads.values()]).norm(dim=0)
        coef = (10 / (norm + 1e-6)).clamp(max=1)
        for n, v in params.items():
            v.grad = grads[n] * coef.view(-1, *[1] * (v.dim() - 1))
        opt.step()
    return step


def modules(k: int, device: Any) -> Callable[[], None]:
    import torch

    nets = [_mlp().to(device) for _ in range(k)]
    targets = [copy.deepcopy(n) for n in nets]
    opts = [torch.optim.Adam(n.parameters(), lr=1e-4) for n in nets]
    b = _batch(k, device)

    def step() -> None:
        for i in range(k):
            o, a, r, no, d = (x[i] for x in b)
            with torch.no_grad():
                y = r + (1 - d) * 0.99 * targets[i](no).amax(1)
            q = nets[i](o).gather(1, a[:, None])[:, 0]
            loss = torch.nn.functional.smooth_l1_loss(q, y)
            opts[i].zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(nets[i].parameters(), 10)
            opts[i].step()
    return step


WAYS = {"manual": manual, "autograd": autograd, "vmap": vmap, "modules": modules,
        "manual+compile": compiled}


def _time(step: Callable[[], None], n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t0) / n


def time_kernels(repeats: int = 3, seeds: int = 10, device: str = "cpu",
                 n: int = 200) -> dict[str, Any]:
    """Median µs per gradient step of each way, K = 1 and K = seeds, rounds interleaved."""
    import statistics

    import torch

    from cra_lang.rl.deep.lockstep import resolve_device

    torch.set_num_threads(1)
    dev = resolve_device(device)
    out: dict[str, Any] = {"device": str(dev), "repeats": repeats, "steps": n, "us": {},
                           "compile_s": {}}
    for k in (1, seeds):
        steps, samples = {}, {}
        for name, make in WAYS.items():
            steps[name] = make(k, dev)
            t0 = time.perf_counter()
            for _ in range(3):
                steps[name]()  # warm-up (compiles the compiled one)
            if name == "manual+compile":
                out["compile_s"][k] = time.perf_counter() - t0
            samples[name] = []
        for _ in range(repeats):
            for name, step in steps.items():
                samples[name].append(_time(step, n) * 1e6)
        out["us"][k] = {name: statistics.median(s) for name, s in samples.items()}
    return out


def format_kernels(res: dict[str, Any]) -> str:
    lines = [f"one gradient step of K Q-networks (µs, median of {res['repeats']} interleaved "
             f"rounds of {res['steps']}), device {res['device']}"]
    for k, row in res["us"].items():
        lines.append(f"K={k}: " + ", ".join(f"{n} {v:.0f}" for n, v in row.items())
                     + f"; compile {res['compile_s'][k]:.1f} s")
    return "\n".join(lines)


__all__ = ["WAYS", "format_kernels", "time_kernels"]
