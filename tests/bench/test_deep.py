"""`cra bench deep`: its own flags, and the equal-work check that precedes any timing."""

from __future__ import annotations

import pytest

from cra_lang.cli.main import main


def test_deep_benchmark_help_is_its_own(capsys):
    assert main(["bench", "deep", "--", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--seeds" in out and "--kernels" in out


@pytest.mark.slow
def test_both_sides_do_the_same_work():
    pytest.importorskip("pycrm")
    pytest.importorskip("stable_baselines3")
    from cra_lang.bench.deep import verify_equal_work

    work = verify_equal_work(50, "cpu")
    assert work["counterfactuals_per_step"] == 33
    assert (work["batch_size"], work["gradient_steps"], work["train_freq"]) == (96, 4, 4)


def test_the_kernels_compute_one_step_each_way():
    pytest.importorskip("torch")
    import torch

    from cra_lang.bench.deep_kernels import WAYS

    for name, make in WAYS.items():
        if name != "manual+compile":  # compiling takes minutes on a loaded host
            make(2, torch.device("cpu"))()


def test_profile_reports_our_trainers_calls(capsys):
    pytest.importorskip("torch")
    assert main(["bench", "deep", "--", "--profile", "--seeds", "2", "--steps", "50"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("our trainer, 2 seeds, 50 steps: CPU ") and "tottime" in out
    assert main(["bench", "deep", "--", "--profile", "--steps", "0"]) == 1


@pytest.mark.slow
def test_numerics_cost_times_each_mode_in_its_own_process(capsys):
    """`--numerics`: one fresh process per mode (MKL and ATen read their settings once), each
    reporting what took effect; the ratios are to `native` within a round."""
    pytest.importorskip("torch")
    assert main(["bench", "deep", "--", "--numerics", "--repeats", "1", "--steps", "60",
                 "--seeds", "2"]) == 0
    out = capsys.readouterr().out
    assert "(invariant: MKL CNR AUTO" in out
    assert "(portable: MKL CNR COMPATIBLE, ATen AVX2)" in out
    assert "(native: MKL CNR OFF" in out and "1.00x native" in out
