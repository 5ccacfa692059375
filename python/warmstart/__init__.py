"""warmstart: iterative solvers with warm starts (predicted initial guesses), the graph network of
gnn/ and the XPBD rod simulator, from numpy and scipy. The solves, guesses, inference and steps
run in the C++ libraries with the GIL released; see docs/python.md.

    import numpy, scipy.sparse, warmstart
    solver = warmstart.ConjugateGradient(preconditioner="jacobi")
    guess = warmstart.ClassicalWarmStart("projection", projection_num_vectors=4)
    for A, b in systems:                      # scipy.sparse SPD matrices, float64 vectors
        x, summary = solver.solve(A, b, warm_start=guess, relative_tolerance=1e-8)
        print(summary.num_iterations, summary.termination)
"""
from ._core import (
    BlockCholesky,
    CallableWarmStart,
    Cholmod,
    ClassicalWarmStart,
    ConjugateGradient,
    DeflatedConjugateGradient,
    GalerkinCombination,
    GaussSeidel,
    GraphNetwork,
    LearnedWarmStart,
    Matrix,
    OuterIterationWarmStart,
    SolveSummary,
    Solver,
    WarmStart,
    build_graph_hierarchy,
    preconditioners,
    warm_start_types,
)
from . import rod

__all__ = [
    "BlockCholesky", "CallableWarmStart", "Cholmod", "ClassicalWarmStart", "ConjugateGradient",
    "DeflatedConjugateGradient", "GalerkinCombination", "GaussSeidel", "GraphNetwork",
    "LearnedWarmStart", "Matrix", "OuterIterationWarmStart", "SolveSummary", "Solver", "WarmStart",
    "build_graph_hierarchy", "preconditioners", "warm_start_types", "rod", "solve",
]


def solve(A, b, x0=None, *, solver=None, warm_start=None, **criteria):
    """Solves A x = b with `solver` (default: Jacobi-preconditioned conjugate gradient) and returns
    (x, SolveSummary); criteria as Solver.solve (relative_tolerance, absolute_tolerance,
    max_num_iterations, structure, lower, upper)."""
    if solver is None:
        solver = ConjugateGradient()
    return solver.solve(A, b, x0, warm_start=warm_start, **criteria)
