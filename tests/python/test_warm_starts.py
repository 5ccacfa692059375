"""Warm starts as persistent Python objects: every classical guess, the Galerkin combination, a
Python callable and the learned guess, all through the library's safeguard."""
import numpy as np
import pytest
import scipy.sparse as sp

import warmstart as ws


def iterations(solver, systems, warm_start):
    return [solver.solve(A, b, warm_start=warm_start, relative_tolerance=1e-8)[1].num_iterations
            for A, b in systems]


def test_every_classical_type_is_reachable_and_named():
    assert ws.warm_start_types() == ["zero", "previous", "extrapolation", "projection"]
    names = [ws.ClassicalWarmStart("zero").name, ws.ClassicalWarmStart("previous").name,
             ws.ClassicalWarmStart("extrapolation", extrapolation_order=2).name,
             ws.ClassicalWarmStart("projection", projection_num_vectors=3).name]
    assert names == ["zero", "previous", "extrapolation(2)", "projection(3)"]


def test_history_persists_across_solves_and_reset_forgets_it(systems):
    solver = ws.ConjugateGradient()
    zero = iterations(solver, systems, ws.ClassicalWarmStart("zero"))
    previous = ws.ClassicalWarmStart("previous")
    with_history = iterations(solver, systems, previous)
    assert with_history[0] == zero[0]  # nothing observed yet: the zero guess
    assert sum(with_history[1:]) < sum(zero[1:])
    assert previous.num_predictions == len(systems)
    previous.reset()
    A, b = systems[0]
    _, summary = solver.solve(A, b, warm_start=previous, relative_tolerance=1e-8)
    assert summary.num_iterations == zero[0]


def test_the_summary_reports_the_guess(systems):
    A, b = systems[1]
    warm_start = ws.ClassicalWarmStart("previous", energy_optimal_scaling=True)
    solver = ws.ConjugateGradient()
    solver.solve(*systems[0], warm_start=warm_start)
    _, summary = solver.solve(A, b, warm_start=warm_start)
    assert summary.warm_start == "previous"
    assert summary.guess_status == "scaled" and summary.guess_scale > 0
    assert summary.guess_time_in_seconds >= 0


def test_classical_options_are_checked_with_the_schema_messages():
    with pytest.raises(ValueError, match=r"extrapolation_order: value 3 is out of range"):
        ws.ClassicalWarmStart("extrapolation", extrapolation_order=3)
    with pytest.raises(ValueError, match=r"projection_num_vectors: value 0 is out of range"):
        ws.ClassicalWarmStart("projection", projection_num_vectors=0)
    with pytest.raises(ValueError, match=r'type: value "krylov" is not allowed \(allowed: zero, previous, extrapolation, projection\)'):
        ws.ClassicalWarmStart("krylov")


def test_galerkin_combination_is_never_worse_than_its_members_in_the_energy_norm(systems):
    solver = ws.ConjugateGradient()
    previous = ws.ClassicalWarmStart("previous")
    extrapolation = ws.ClassicalWarmStart("extrapolation")
    combined = ws.GalerkinCombination([previous, extrapolation])
    assert combined.name.startswith("galerkin(")
    for A, b in systems[:-1]:
        solver.solve(A, b, warm_start=combined, relative_tolerance=1e-10)
    A, b = systems[-1]
    exact, _ = ws.Cholmod().solve(A, b)
    energy = lambda x: float((x - exact) @ (A @ (x - exact)))
    combined_guess, _ = combined.predict(A, b)
    for member in (previous, extrapolation):
        member_guess, _ = member.predict(A, b)
        assert energy(combined_guess) <= energy(member_guess) * (1 + 1e-9)


def test_a_python_callable_is_a_guess_with_history(systems):
    seen = []
    guess = ws.CallableWarmStart(lambda A, b: seen[-1] if seen else None,
                                 observe=lambda A, b, x: seen.append(x.copy()), name="my_previous")
    solver = ws.ConjugateGradient()
    mine = iterations(solver, systems, guess)
    library = iterations(solver, systems, ws.ClassicalWarmStart("previous"))
    assert mine == library
    assert len(seen) == len(systems)
    _, summary = solver.solve(*systems[0], warm_start=guess)
    assert summary.warm_start == "my_previous"


@pytest.mark.parametrize("bad_guess, status", [
    (lambda A, b: np.full(b.shape, np.nan), "rejected_non_finite"),
    (lambda A, b: np.ones(3), "rejected_wrong_size"),
    (lambda A, b: None, "rejected_wrong_size"),
    (lambda A, b: "not a vector", "rejected_wrong_size"),
])
def test_a_bad_callable_guess_goes_through_the_safeguard(systems, bad_guess, status):
    A, b = systems[0]
    solver = ws.ConjugateGradient()
    x, summary = solver.solve(A, b, warm_start=ws.CallableWarmStart(bad_guess),
                              relative_tolerance=1e-8)
    _, cold = solver.solve(A, b, relative_tolerance=1e-8)
    assert summary.guess_status == status
    assert summary.converged and summary.num_iterations == cold.num_iterations


def test_a_terrible_callable_guess_costs_iterations_never_correctness(systems):
    A, b = systems[0]
    x, summary = ws.ConjugateGradient().solve(
        A, b, warm_start=ws.CallableWarmStart(lambda A, b: 1e6 * np.ones(b.shape)),
        relative_tolerance=1e-8)
    assert summary.converged and summary.guess_status == "accepted"
    assert np.linalg.norm(b - A @ x) <= 1e-8 * np.linalg.norm(b)


def test_an_exception_in_a_callable_is_raised_after_the_solve(systems):
    def broken(A, b):
        raise RuntimeError("my guess broke")
    with pytest.raises(RuntimeError, match="my guess broke"):
        ws.ConjugateGradient().solve(*systems[0], warm_start=ws.CallableWarmStart(broken))


def test_the_callable_receives_the_matrix_it_was_given(systems):
    A, b = systems[0]
    received = []
    ws.ConjugateGradient().solve(A, b, warm_start=ws.CallableWarmStart(
        lambda M, rhs: received.append((M, rhs)) or None))
    assert received[0][0] is A and np.array_equal(received[0][1], b)


def test_predict_and_observe_can_be_called_directly(systems):
    A, b = systems[0]
    previous = ws.ClassicalWarmStart("previous")
    guess, status = previous.predict(A, b)
    assert status == "accepted" and not guess.any()
    x = np.arange(b.size, dtype=float)
    previous.observe(A, b, x)
    guess, _ = previous.predict(A, b)
    assert np.array_equal(guess, x)
    previous.observe(A, b, np.full(b.size, np.inf))
    assert previous.num_ignored_observations == 1


def outer_iteration_systems(num_steps=4, num_outer=3, n=40, seed=5):
    """A nonlinear solve's systems: per step, outer iterations whose right-hand sides shrink by
    orders of magnitude (the corrections of Newton-like iterations), slowly changing over steps."""
    rng = np.random.default_rng(seed)
    laplacian = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csr")
    shapes = [rng.standard_normal(n) for _ in range(num_outer)]
    return [[((laplacian + sp.diags(np.full(n, 0.1 + 0.01 * s))).tocsr(),
              10.0 ** (-3 * k) * (shapes[k] + 0.05 * s))
             for k in range(num_outer)] for s in range(num_steps)]


def test_one_warm_start_per_outer_iteration_keeps_one_history_per_slot():
    steps = outer_iteration_systems()
    slots = [ws.ClassicalWarmStart("previous") for _ in range(3)]
    outer = ws.OuterIterationWarmStart(slots)
    assert outer.name == "previous" and outer.slots == slots
    assert not outer.has_informed_guess(40)
    solver = ws.ConjugateGradient()
    solutions = []
    for s, systems in enumerate(steps):
        solutions.append([])
        for k, (A, b) in enumerate(systems):
            outer.begin_outer_iteration(k)
            assert outer.current_slot == k
            guess, status = outer.predict(A, b)
            # Slot k's "previous" is the last step's solution of the same outer iteration.
            expected = solutions[s - 1][k] if s > 0 else np.zeros(40)
            assert np.array_equal(guess, expected)
            x, summary = solver.solve(A, b, warm_start=outer, relative_tolerance=1e-10)
            assert summary.converged
            solutions[-1].append(x)
    assert outer.has_informed_guess(40)
    assert [slot.num_predictions for slot in slots] == [2 * len(steps)] * 3
    outer.begin_outer_iteration(7)  # later outer iterations: the last slot
    assert outer.current_slot == 2
    outer.reset()
    assert not any(slot.has_informed_guess(40) for slot in slots)


def test_per_slot_history_beats_one_shared_history():
    steps = outer_iteration_systems(num_steps=6)
    solver = ws.ConjugateGradient()
    def total_iterations(warm_start):
        total = 0
        for systems in steps:
            for k, (A, b) in enumerate(systems):
                warm_start.begin_outer_iteration(k)  # ignored by a plain warm start
                total += solver.solve(A, b, warm_start=warm_start,
                                      relative_tolerance=1e-8)[1].num_iterations
        return total
    per_slot = total_iterations(
        ws.OuterIterationWarmStart([ws.ClassicalWarmStart("previous") for _ in range(3)]))
    shared = total_iterations(ws.ClassicalWarmStart("previous"))
    assert per_slot < shared


def test_outer_iteration_slots_mix_kinds_and_report_callback_errors():
    calls = []
    def predict(A, b):
        calls.append(b.size)
        raise RuntimeError("slot 0 failed")
    outer = ws.OuterIterationWarmStart([ws.CallableWarmStart(predict, name="mine"),
                                        ws.ClassicalWarmStart("zero")])
    assert outer.name == "mine, later zero"
    A, b = outer_iteration_systems()[0][0]
    outer.begin_outer_iteration(0)
    with pytest.raises(RuntimeError, match="slot 0 failed"):
        ws.ConjugateGradient().solve(A, b, warm_start=outer)
    assert calls == [40]
    with pytest.raises(ValueError, match="needs at least one slot"):
        ws.OuterIterationWarmStart([])
    previous = ws.ClassicalWarmStart("previous")
    with pytest.raises(ValueError, match="slots 0 and 1 are the same object"):
        ws.OuterIterationWarmStart([previous, previous])
    with pytest.raises(ValueError, match="outer_iteration = -1 must be >= 0"):
        outer.begin_outer_iteration(-1)
    with pytest.raises(AttributeError, match="only an OuterIterationWarmStart has slots"):
        previous.slots
