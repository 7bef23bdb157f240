"""The deep algorithms as flags of one SB3 DQN: the table `train_deep` reads (Section 4.6, 5.4).

DQN, CRM-DQN (Algorithm 3), CDQN (Algorithm 4) and their RS-CRA variants (Section 6.4.2) are
the same `stable_baselines3.DQN`; they differ only in which counterfactual set the buffer
stores, how batch and buffer are scaled and how many gradient steps follow each env step (β).
HCRA-DQN and HRM-DQN (Algorithm 6) add an option layer (`cra_lang.rl.deep.hierarchical`).
No torch or SB3 import here: the table is cheap to read.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DeepAlgo:
    """One variant: what differs between the thesis's deep algorithms.

    `counterfactuals`: "none" (real transition only), "states" (every machine state at the real
    counter values: CRM on the machine's states) or "configs" (every configuration of the
    reachable set: CDQN).  `scale` multiplies batch and buffer by the number of non-terminal
    machine states |U| (Algorithms 3, 4 line 1 and 15/20).  `beta` True uses the preset's β.
    """

    name: str
    counterfactuals: str
    scale: bool
    beta: bool
    shaping: bool = False
    hierarchical: bool = False
    description: str = ""


ALGORITHMS: dict[str, DeepAlgo] = {a.name: a for a in (
    DeepAlgo("dqn", "none", False, False, description="DQN on the product MDP (baseline)"),
    DeepAlgo("crm-dqn", "states", True, False,
             description="Algorithm 3: counterfactuals over machine states, batch/buffer × |U|"),
    DeepAlgo("cdqn", "configs", True, True,
             description="Algorithm 4: counterfactuals over configurations, β gradient steps"),
    DeepAlgo("crm-dqn+rs", "states", True, False, shaping=True,
             description="CRM-DQN trained on the RS-CRA shaped reward"),
    DeepAlgo("cdqn+rs", "configs", True, True, shaping=True,
             description="CDQN trained on the RS-CRA shaped reward (Section 6.4.2)"),
    DeepAlgo("hcra-dqn", "configs", True, True, hierarchical=True,
             description="Algorithm 6: options between configurations, one network each level"),
    DeepAlgo("hrm-dqn", "states", True, False, hierarchical=True,
             description="HRM: options between machine states, CRM-style counterfactuals"),
)}


def get_algo(name: str) -> DeepAlgo:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"unknown deep algorithm {name!r} (known: {', '.join(ALGORITHMS)})"
                         ) from None


__all__ = ["ALGORITHMS", "DeepAlgo", "get_algo"]
