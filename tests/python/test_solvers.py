"""Every solver and preconditioner from Python: agrees with the library called from C++ on the
same systems bit for bit, converges to scipy's direct solution, and rejects bad input with a clear
exception that changes nothing."""
import subprocess
import threading
import time

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import warmstart as ws
from conftest import program, spd_sequence

# The relative error of an iterative solution at rtol 1e-8 on these well-conditioned systems
# (condition number < 1e3): rtol times the condition number, with margin.
SOLUTION_TOLERANCE = 1e-5

SOLVERS = {
    "cg-none": lambda: ws.ConjugateGradient(preconditioner="none"),
    "cg-jacobi": lambda: ws.ConjugateGradient(preconditioner="jacobi"),
    "cg-block_jacobi": lambda: ws.ConjugateGradient(preconditioner="block_jacobi"),
    "cg-incomplete_cholesky": lambda: ws.ConjugateGradient(preconditioner="incomplete_cholesky"),
    "deflated-jacobi": lambda: ws.DeflatedConjugateGradient(recycled_dimension=4,
                                                            harvest_num_directions=16),
    "gauss_seidel": lambda: ws.GaussSeidel(),
    "block_gauss_seidel": lambda: ws.GaussSeidel(block_size=2, sweep="symmetric"),
    "sor": lambda: ws.GaussSeidel(relaxation=1.5),
    "cholmod": lambda: ws.Cholmod(),
    "block_cholesky": lambda: ws.BlockCholesky(block_size=2),
}
WARM_STARTS = {
    "none": lambda: None,
    "zero": lambda: ws.ClassicalWarmStart("zero"),
    "previous": lambda: ws.ClassicalWarmStart("previous"),
    "extrapolation1": lambda: ws.ClassicalWarmStart("extrapolation", extrapolation_order=1),
    "extrapolation2": lambda: ws.ClassicalWarmStart("extrapolation", extrapolation_order=2),
    "projection": lambda: ws.ClassicalWarmStart("projection"),
}


def write_systems(path, systems):
    with open(path, "w") as out:
        out.write(f"{len(systems)} {systems[0][0].shape[0]}\n")
        for A, b in systems:
            out.write(f"{A.nnz}\n")
            for array in (A.indptr, A.indices):
                out.write(" ".join(str(int(v)) for v in array) + "\n")
            for array in (A.data, b):
                out.write(" ".join(f"{v:.17g}" for v in array) + "\n")


def test_every_preconditioner_is_reachable():
    assert sorted(ws.preconditioners()) == sorted(["none", "jacobi", "block_jacobi",
                                                   "incomplete_cholesky"])
    assert {name.split("-")[1] for name in SOLVERS if name.startswith("cg-")} == set(
        ws.preconditioners())


@pytest.mark.parametrize("solver_name", SOLVERS)
@pytest.mark.parametrize("warm_start_name", WARM_STARTS)
def test_agrees_with_the_library_called_from_cpp_bit_for_bit(tmp_path, systems, solver_name,
                                                              warm_start_name):
    path = tmp_path / "systems.txt"
    write_systems(path, systems)
    lines = subprocess.run([program("reference_solves"), str(path), solver_name, warm_start_name],
                           check=True, capture_output=True, text=True).stdout.splitlines()
    solver = SOLVERS[solver_name]()
    warm_start = WARM_STARTS[warm_start_name]()
    deflated_solves = 0
    for (A, b), line in zip(systems, lines, strict=True):
        x, summary = solver.solve(A, b, warm_start=warm_start, relative_tolerance=1e-8,
                                  max_num_iterations=2000)
        termination, iterations, recycled_dimension, *values = line.split()
        assert summary.termination == termination
        assert summary.num_iterations == int(iterations)
        assert summary.recycled_dimension == int(recycled_dimension)
        assert np.array_equal(x, np.array([float.fromhex(v) for v in values]))
        deflated_solves += summary.recycled_dimension > 0
    # The deflated solver's later solves use the space of the earlier ones, in both languages.
    assert (deflated_solves > 0) == solver_name.startswith("deflated")


@pytest.mark.parametrize("solver_name", SOLVERS)
def test_converges_to_the_direct_solution(systems, solver_name):
    A, b = systems[0]
    x, summary = SOLVERS[solver_name]().solve(A, b, relative_tolerance=1e-8, max_num_iterations=2000)
    assert summary.converged, summary.brief_report()
    reference = spla.spsolve(A.tocsc(), b)
    assert np.linalg.norm(x - reference) <= SOLUTION_TOLERANCE * np.linalg.norm(reference)
    assert summary.final_residual_norm == pytest.approx(np.linalg.norm(b - A @ x), rel=1e-9)
    assert summary.final_residual_norm <= summary.tolerance


def test_summary_has_every_field(systems):
    A, b = systems[0]
    x, summary = ws.ConjugateGradient(record_residual_history=True).solve(A, b)
    assert summary.solver == "conjugate_gradient(jacobi)"
    assert summary.termination == "converged" and summary.converged and summary.usable
    assert summary.num_iterations > 0 and summary.time_in_seconds >= 0
    assert summary.rhs_norm == pytest.approx(np.linalg.norm(b))
    assert summary.initial_residual_norm == pytest.approx(np.linalg.norm(b))
    assert len(summary.residual_history) == summary.num_iterations + 1
    assert summary.warm_start == "" and summary.guess_time_in_seconds == -1
    assert "converged" in summary.brief_report()


def test_budget_exhaustion_is_a_summary_not_an_exception(systems):
    A, b = systems[0]
    x, summary = ws.ConjugateGradient(preconditioner="none").solve(A, b, max_num_iterations=3,
                                                                   relative_tolerance=1e-12)
    assert summary.termination == "max_iterations" and summary.num_iterations == 3
    assert np.all(np.isfinite(x))


def test_any_scipy_format_and_a_prepared_matrix_give_the_same_solution(systems):
    A, b = systems[0]
    solver = ws.ConjugateGradient()
    x_csr, _ = solver.solve(A, b)
    x_csc, _ = solver.solve(A.tocsc(), b)
    x_matrix, _ = solver.solve(ws.Matrix(A), b)
    assert np.array_equal(x_csr, x_csc) and np.array_equal(x_csr, x_matrix)


def test_gauss_seidel_solves_a_general_matrix_when_declared():
    n = 20
    A = sp.diags([-1.0, 4.0, -2.0], [-1, 0, 1], shape=(n, n), format="csr")  # not symmetric
    b = np.ones(n)
    x, summary = ws.GaussSeidel().solve(A, b, structure="general", relative_tolerance=1e-10)
    assert summary.converged
    assert np.linalg.norm(A @ x - b) <= 1e-9 * np.linalg.norm(b)
    with pytest.raises(ValueError, match="needs a symmetric positive definite operator"):
        ws.ConjugateGradient().solve(A, b, structure="general")


def test_bounds_give_the_projected_gauss_seidel_solution():
    n = 10
    A = sp.diags([-1.0, 2.5, -1.0], [-1, 0, 1], shape=(n, n), format="csr")
    b = np.linspace(-1, 1, n)
    lower = np.zeros(n)
    x, summary = ws.GaussSeidel().solve(A, b, lower=lower, relative_tolerance=1e-10)
    assert summary.converged and np.all(x >= 0)
    with pytest.raises(ValueError, match="does not honour bounds"):
        ws.ConjugateGradient().solve(A, b, lower=lower)


# ---------------------------------------------------------------------------------------------
# Bad input: a clear exception, and nothing changes (inputs, the solver's next result, the warm
# start's history and counters).

def bad_inputs():
    A, b = spd_sequence(num_systems=1, n=8)[0]
    nonsymmetric = A.tolil()
    nonsymmetric[0, 1] = 5.0
    with_nan = A.copy()
    with_nan.data[3] = np.nan
    b_nan = b.copy()
    b_nan[2] = np.nan
    return A, b, [
        ("non-square", sp.random(8, 9, density=0.5, format="csr"), b, ValueError,
         "8 x 9, must be square"),
        ("non-symmetric", nonsymmetric.tocsr(), b, ValueError, r"not symmetric: A\[0, 1\] = 5"),
        ("matrix dtype", A.astype(np.float32), b, TypeError, "dtype is float32, expected float64"),
        ("dense matrix", A.toarray(), b, TypeError, "expected a scipy.sparse matrix"),
        ("rhs dtype", A, b.astype(np.float32), TypeError, "b: dtype is float32"),
        ("rhs list", A, list(b), TypeError, "b: expected a numpy array"),
        ("rhs shape", A, b.reshape(-1, 1), ValueError, r"b: expected a 1-D array, got shape \(8, 1\)"),
        ("rhs size", A, b[:5], ValueError, "rhs has 5 entries, operator has 8 rows"),
        ("rhs NaN", A, b_nan, ValueError, "rhs contains NaN or inf"),
        ("matrix NaN", with_nan, b, ValueError, "matrix contains NaN or inf"),
    ]


@pytest.mark.parametrize("case", range(len(bad_inputs()[2])), ids=[c[0] for c in bad_inputs()[2]])
def test_bad_input_raises_and_changes_nothing(case):
    A_good, b_good, cases = bad_inputs()
    _, A, b, error, message = cases[case]
    solver = ws.ConjugateGradient()
    warm_start = ws.ClassicalWarmStart("projection")
    x_first, _ = solver.solve(A_good, b_good, warm_start=warm_start)
    predictions = warm_start.num_predictions
    A_before = A.copy() if sp.issparse(A) else np.array(A, copy=True)
    b_before = np.array(b, copy=True)
    with pytest.raises(error, match=message):
        solver.solve(A, b, warm_start=warm_start)
    assert warm_start.num_predictions == predictions
    assert warm_start.num_ignored_observations == 0
    if sp.issparse(A):
        assert (A != A_before).nnz == 0 or np.isnan(A.data).any()
    assert np.array_equal(np.asarray(b, dtype=float), np.asarray(b_before, dtype=float), equal_nan=True)
    # The solver and the warm start continue as if the bad call had not happened.
    fresh = ws.ClassicalWarmStart("projection")
    reference_solver = ws.ConjugateGradient()
    reference_solver.solve(A_good, b_good, warm_start=fresh)
    x_next, summary_next = solver.solve(A_good, 1.1 * b_good, warm_start=warm_start)
    x_reference, summary_reference = reference_solver.solve(A_good, 1.1 * b_good, warm_start=fresh)
    assert np.array_equal(x_next, x_reference)
    assert summary_next.num_iterations == summary_reference.num_iterations


def test_bad_guess_or_criteria_raise_with_the_library_message(systems):
    A, b = systems[0]
    solver = ws.ConjugateGradient()
    with pytest.raises(ValueError, match="initial guess has 3 entries, operator has 60 rows"):
        solver.solve(A, b, np.zeros(3))
    with pytest.raises(ValueError, match=r"invalid stopping criteria: relative_tolerance = 2 must be in \[0, 1\)"):
        solver.solve(A, b, relative_tolerance=2.0)
    with pytest.raises(ValueError, match="max_num_iterations = -1 must be >= 0"):
        solver.solve(A, b, max_num_iterations=-1)
    with pytest.raises(ValueError, match="either x0 or warm_start"):
        solver.solve(A, b, np.zeros(60), warm_start=ws.ClassicalWarmStart())


def test_options_are_validated_with_the_library_messages():
    with pytest.raises(ValueError, match="block_size = 0 must be >= 1"):
        ws.ConjugateGradient(preconditioner="block_jacobi", block_size=0)
    with pytest.raises(ValueError, match=r'preconditioner: value "ilu" is not allowed \(allowed: jacobi, none, block_jacobi, incomplete_cholesky\)'):
        ws.ConjugateGradient(preconditioner="ilu")
    with pytest.raises(ValueError, match=r"relaxation = 2 must be in \(0, 2\)"):
        ws.GaussSeidel(relaxation=2.0)
    with pytest.raises(ValueError, match="residual_check_interval = 0 must be >= 1"):
        ws.GaussSeidel(residual_check_interval=0)
    with pytest.raises(ValueError, match='sweep: value "backward" is not allowed'):
        ws.GaussSeidel(sweep="backward")
    with pytest.raises(ValueError, match='factorization: value "qr" is not allowed'):
        ws.Cholmod(factorization="qr")


def test_the_deflated_solver_keeps_its_space_across_solves_and_drops_one_of_another_size():
    sequence = spd_sequence(num_systems=6, n=200, seed=3)
    solver = ws.DeflatedConjugateGradient(recycled_dimension=6, harvest_num_directions=24)
    plain = ws.ConjugateGradient()
    assert solver.name == "deflated_conjugate_gradient(jacobi,6)" and solver.recycled_dimension == 0
    deflated_iterations = plain_iterations = 0
    for k, (A, b) in enumerate(sequence):
        x, summary = solver.solve(A, b, relative_tolerance=1e-10, max_num_iterations=5000)
        x_plain, summary_plain = plain.solve(A, b, relative_tolerance=1e-10, max_num_iterations=5000)
        assert summary.converged, summary.brief_report()
        assert summary.recycled_dimension == (0 if k == 0 else 6), summary.recycled_space_note
        assert np.linalg.norm(b - A @ x) <= summary.tolerance * (1 + 1e-6)
        deflated_iterations += summary.num_iterations
        plain_iterations += summary_plain.num_iterations
    assert deflated_iterations < plain_iterations
    assert solver.recycled_dimension == 6 and solver.recycled_space.shape == (200, 6)
    # A system of another size: the space is dropped (and said so), the solve still converges.
    A, b = spd_sequence(num_systems=1, n=150, seed=4)[0]
    x, summary = solver.solve(A, b, relative_tolerance=1e-10, max_num_iterations=5000)
    assert summary.converged and summary.recycled_dimension == 0
    assert "recycled space dropped: it has 200 rows, the system 150" in summary.recycled_space_note
    assert np.allclose(x, spla.spsolve(A.tocsc(), b), rtol=SOLUTION_TOLERANCE, atol=0)
    assert solver.recycled_space.shape == (150, 6)
    solver.reset_recycled_space()
    assert solver.recycled_dimension == 0
    # The other solvers leave the recycled fields at -1.
    assert summary_plain.recycled_dimension == -1 and summary_plain.recycled_space_seconds == -1


def test_the_deflated_solver_options_are_validated_with_the_library_messages():
    with pytest.raises(ValueError, match=r"recycled_dimension: value 0 is out of range \(\[1, 256\], an integer\)"):
        ws.DeflatedConjugateGradient(recycled_dimension=0)
    with pytest.raises(ValueError, match=r"max_rate_ratio: value 0 is out of range \(> 0\)"):
        ws.DeflatedConjugateGradient(max_rate_ratio=0.0)
    with pytest.raises(ValueError, match='preconditioner: value "ilu" is not allowed'):
        ws.DeflatedConjugateGradient(preconditioner="ilu")


def test_cholmod_reuses_its_factorization_for_the_same_matrix(systems):
    A, b = systems[0]
    cholmod = ws.Cholmod()
    cholmod.solve(A, b)
    x, summary = cholmod.solve(A, 2.0 * b)
    assert summary.converged
    assert np.linalg.norm(A @ x - 2.0 * b) <= 1e-8 * np.linalg.norm(2.0 * b)
    assert (cholmod.num_numeric_factorizations, cholmod.num_reused_factorizations) == (1, 1)


def test_block_cholesky_reuses_its_analysis_and_factorization_and_counts_its_fill(systems):
    # The same matrix twice: one analysis, one numeric factorisation and one reuse; a matrix with
    # the same pattern and other values: a new factorisation on the kept analysis. Its fill counts
    # scalar entries of L, so it is at least the lower triangle of A (diagonal included).
    A, b = systems[0]
    block = ws.BlockCholesky(block_size=3)
    assert block.factor_nonzeros == -1
    block.solve(A, b)
    x, summary = block.solve(A, 2.0 * b)
    assert summary.converged and summary.solver == "block_cholesky"
    assert np.linalg.norm(A @ x - 2.0 * b) <= 1e-8 * np.linalg.norm(2.0 * b)
    assert (block.num_symbolic_analyses, block.num_numeric_factorizations,
            block.num_reused_factorizations) == (1, 1, 1)
    block.solve(2.0 * A, b)
    assert (block.num_symbolic_analyses, block.num_numeric_factorizations) == (1, 2)
    assert block.factor_nonzeros >= sp.tril(A).nnz
    with pytest.raises(ValueError, match="block_size"):
        ws.BlockCholesky(block_size=7)
    with pytest.raises(ValueError, match="max_num_refinements"):
        ws.BlockCholesky(max_num_refinements=-1)


def test_an_indefinite_matrix_is_a_numerical_failure_not_an_exception():
    A = sp.diags([1.0, -1.0, 1.0], format="csr")
    b = np.ones(3)
    x, summary = ws.Cholmod().solve(A, b)
    assert summary.termination == "numerical_failure" and np.all(np.isfinite(x))


def test_the_function_form_solves_with_conjugate_gradient_by_default(systems):
    A, b = systems[0]
    x, summary = ws.solve(A, b, relative_tolerance=1e-10)
    assert summary.solver == "conjugate_gradient(jacobi)" and summary.converged
    x_gs, summary_gs = ws.solve(A, b, solver=ws.GaussSeidel(), relative_tolerance=1e-10)
    assert summary_gs.solver.startswith("gauss_seidel") and np.allclose(x, x_gs, rtol=1e-6)


def test_a_long_solve_releases_the_gil():
    side = 200
    one_d = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(side, side))
    A = (sp.kron(one_d, sp.identity(side)) + sp.kron(sp.identity(side), one_d)).tocsr()
    b = np.ones(side * side)
    matrix = ws.Matrix(A)
    solver = ws.ConjugateGradient(preconditioner="none")
    result = {}

    def solve():
        result["start"] = time.perf_counter()
        result["summary"] = solver.solve(matrix, b, relative_tolerance=1e-13,
                                         max_num_iterations=3000)[1]
        result["end"] = time.perf_counter()

    thread = threading.Thread(target=solve)
    stamps = []
    thread.start()
    while thread.is_alive():
        stamps.append(time.perf_counter())
        time.sleep(0.001)
    thread.join()
    inside = [t for t in stamps if result["start"] <= t <= result["end"]]
    duration = result["end"] - result["start"]
    # Held, the GIL would stop this thread for the whole solve; released, it runs every ~1 ms
    # (a loaded machine may deschedule it for a while, hence the generous bound).
    assert duration > 0.05, "the solve is too short to tell"
    gaps = np.diff([result["start"], *inside, result["end"]])
    assert gaps.max() < 0.5 * duration
