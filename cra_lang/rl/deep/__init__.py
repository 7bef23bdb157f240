"""Function approximation for CRAs (Bester 2024, Sections 4.6, 5.4, 6.4.2) on Stable-Baselines3.

The only torch/SB3 importers in cra-lang: nothing the CLI loads at startup imports this package.
One concept per module, imports in this order (no cycles):

    buffer        the counterfactual replay buffer (any SB3 off-policy agent)
    normalize     obs_normalize: the ground-observation scaling both trainers apply
    env           product envs of a run (Products, Decoder, the info-sharing vec env)
    generators    counterfactual experience: StatesAt/StateGenerator (CRM), Shaped (+RS)
    evaluation    greedy episodes and the evaluation callback
    rows          BatchedRows: K envs' counterfactual rows in one batched machine step
    segments      action repeat and n-step rows (Decisions, SpanWindow; the SB3 path's
                  ActionRepeat and SpanGenerator): one definition for both trainers
    dqn           build_dqn: DQN, CRM-DQN, CDQN and their +RS variants
    hierarchical  build_hierarchical: HCRA-DQN and HRM-DQN (options from cra_lang.rl.options)
    ppo           build_ppo: SB3's PPO on the product MDP (no counterfactuals)
    train         train_deep: a variant name to a learning curve
    memory        replay memory per seed of the lockstep trainer (no torch: chunk planning)
    replay        StackedReplay: K per-seed replay buffers in one set of tensors
    stacked       StackedQ: K Q-networks, SB3's DQN gradient step for all of them at once
    lockstep_agent  DeepLockstep: one run's K envs, rows, buffers, networks, random streams
    lockstep_options  OptionLockstep: HCRA-DQN/HRM-DQN's two levels for K seeds
    lockstep      the deep lockstep trainer: K seeds of DQN/CRM-DQN/CDQN(+RS)/HCRA-DQN/HRM-DQN
"""
