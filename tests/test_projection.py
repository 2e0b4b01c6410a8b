"""Projections of an experiment's wall time: the taps benchmark's and the progress ETA, both scheduling the beds as run_experiment does."""
import numpy as np

from pipeline.experiment import tap_samples
from pipeline.projection import TapCost, critical_path, eta_seconds, project
from pipeline.protocols import Protocol

# Seconds per tap equal to Gamma with one worker, three times that with two busy; a deposit 1 s.
ALONE = TapCost(np.array([0.0, 10.0]), np.array([0.0, 10.0]), 1.0)
SHARED = TapCost(np.array([0.0, 10.0]), np.array([0.0, 30.0]), 3.0)


def test_a_constant_run_shares_the_machine_only_while_its_parent_runs():
    # Ramp: deposit, Gamma 1 2 3 up, 2 1 down; the constant run at 2 starts from tap 4.
    p = Protocol(kind="annealing", beds=1, delta_gamma=1.0, gamma_max=3.0, cycles=1,
                 constant_gammas=(2.0,), constant_taps=3)
    result = project(p, ALONE, SHARED, workers=2)
    # Alone until tap 4 is saved: 1 + 1 + 2 + 3 + 2 = 9 s. Then the ramp's last tap (Gamma 1,
    # 3 s shared) runs beside the constant run's first tap (6 s shared), which is half done at
    # 12 s and finishes alone 1 s later; its two other taps take 2 s each alone: 17 s.
    assert result.wall == 17.0
    assert result.alone == 14.0
    assert result.serial == 1 + 1 + 2 + 3 + 2 + 1 + 3 * 2
    assert project(p, ALONE, SHARED, workers=1).wall == result.serial


def test_beds_that_always_run_side_by_side_pay_the_shared_price():
    p = Protocol(kind="annealing", beds=2, delta_gamma=1.0, gamma_max=2.0, cycles=1, constant_gammas=())
    result = project(p, ALONE, SHARED, workers=2)
    # Each bed: deposit, Gamma 1 2 up, 1 down: 3 + 3 + 6 + 3 s shared, both at once.
    assert result.wall == 15.0 and result.alone == 0.0
    assert result.serial == 2 * (1 + 1 + 2 + 1)


def test_the_eta_fits_seconds_against_gamma_and_schedules_what_is_left():
    p = Protocol(kind="annealing", beds=1, delta_gamma=1.0, gamma_max=3.0, cycles=1,
                 constant_gammas=(2.0,), constant_taps=3)
    # Seen so far: the deposit (1 s) and taps from Gamma 1 to 2 that took 1 + Gamma seconds.
    samples = [("deposit", 0.0, 1.0)] + [("up", g, 1.0 + g) for g in (1.0, 1.25, 1.5, 1.75, 2.0)]
    # Left: the ramp's Gamma 3 and 2 (4 + 3 s, tap 4 saved at 7 s: the constant run starts), its
    # last tap (Gamma 1, 2 s) beside the constant run's three taps at Gamma 2 (3 s each): 16 s.
    assert abs(eta_seconds(p, samples, saved=[3, 0], workers=2) - 16.0) < 1e-9
    # Fewer taps, or too narrow a range of Gamma, for a slope: the shape 1 + Gamma / 3 scaled to
    # them. One tap at Gamma 1.5 that took 3 s: 2 s at Gamma 0, so 2 + 2/3 Gamma; left: Gamma 3
    # and 2 (4 + 10/3 s), then Gamma 1 (8/3 s) beside three taps at Gamma 2 (10/3 s each).
    eta = eta_seconds(p, [("up", 1.5, 3.0)], saved=[3, 0], workers=2)
    assert abs(eta - (4 + 10 / 3 + 3 * 10 / 3)) < 1e-9
    assert eta_seconds(p, [("deposit", 0.0, 1.0)], saved=[1, 0], workers=2) is None


def test_eta_samples_share_time_between_polls_and_skip_a_restarted_bed():
    info = {"taps_done": 7, "seconds": 30.0, "gamma": 2.0, "phase": "up"}
    assert tap_samples((5, 20.0), info) == [("up", 2.0, 5.0)] * 2
    # After a resume the bed's clock starts again while the stale progress file said more.
    assert tap_samples((646, 3400.0), dict(info, taps_done=647, seconds=10.0)) == []
    assert tap_samples(None, info) == [] and tap_samples((7, 30.0), info) == []


def test_the_critical_path_is_the_longest_chain_of_dependent_taps():
    p = Protocol(kind="annealing", beds=1, delta_gamma=1.0, gamma_max=3.0, cycles=1,
                 constant_gammas=(2.0, 1.0), constant_taps=3)
    # Ramp: deposit 1 s, Gamma 1 2 3 up, 2 1 down (9 s in all). The run at 2 starts from tap 4
    # (deposit to Gamma 2 down: 9 s) and adds 3 x 2 s; the run at 1 starts from tap 5 (10 s) and
    # adds 3 x 1 s. The longest chain: 9 + 6 = 15 s, whatever the number of workers.
    assert critical_path(p, ALONE) == 15.0
    assert project(p, ALONE, ALONE, workers=8).wall == 15.0


def test_tap_costs_from_saved_entries_average_per_gamma_in_seconds_or_steps():
    from types import SimpleNamespace as Entry
    saved = [Entry(phase="deposit", gamma=0.0, wall_seconds=9.0, settle_steps=900),
             Entry(phase="up", gamma=1.0, wall_seconds=2.0, settle_steps=200),
             Entry(phase="down", gamma=1.0, wall_seconds=4.0, settle_steps=400),
             Entry(phase="up", gamma=2.0, wall_seconds=5.0, settle_steps=500),
             Entry(phase="start", gamma=2.0, wall_seconds=99.0, settle_steps=0)]  # not a tap
    seconds, steps = TapCost.of(saved), TapCost.of(saved, "settle_steps")
    assert seconds.gammas.tolist() == [1.0, 2.0] and seconds.seconds.tolist() == [3.0, 5.0]
    assert seconds.deposit == 9.0
    assert steps.seconds.tolist() == [300.0, 500.0] and steps.deposit == 900.0
