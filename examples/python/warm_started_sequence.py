"""A warm-started sequence of scipy systems: the iterations each guess needs.

A 2-D diffusion problem whose coefficient drifts slowly over 20 "time steps" (5-point stencil,
64 x 64 unknowns, SPD), solved by Jacobi-preconditioned conjugate gradient to rtol 1e-8 with every
classical guess, their Galerkin combination and a guess written in Python, against the zero guess
and CHOLMOD. Run from the build tree:
    PYTHONPATH=build/python /usr/bin/python3 examples/python/warm_started_sequence.py
"""
import argparse
import time

import numpy as np
import scipy.sparse as sp

import warmstart as ws


def diffusion_sequence(side, num_systems, seed=1):
    """The systems A_k x = b_k: -div(c_k grad u) + 0.01 u = f_k on a side x side grid."""
    rng = np.random.default_rng(seed)
    n = side * side
    one_d = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(side, side))
    identity = sp.identity(side)
    laplacian = (sp.kron(one_d, identity) + sp.kron(identity, one_d)).tocsr()
    source = rng.standard_normal(n)
    drift = rng.standard_normal(n)
    for k in range(num_systems):
        coefficient = 1.0 + 0.3 * np.sin(0.05 * k)
        A = (coefficient * laplacian + 0.01 * sp.identity(n)).tocsr()
        b = source + 0.05 * k * drift
        yield A, b


def python_guess():
    """A guess written in Python: linear extrapolation of the last two solutions, kept in a list
    (the same as extrapolation(1), to show the hook; any callable A, b -> x0 works)."""
    history = []
    def predict(A, b):
        if len(history) < 2:
            return history[-1] if history else None
        return 2.0 * history[-1] - history[-2]
    def observe(A, b, x):
        history.append(x.copy())
        del history[:-2]
    return ws.CallableWarmStart(predict, observe=observe, reset=history.clear, name="python_extrapolation")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=64)
    parser.add_argument("--systems", type=int, default=20)
    args = parser.parse_args()
    systems = list(diffusion_sequence(args.side, args.systems))
    previous = ws.ClassicalWarmStart("previous")
    projection = ws.ClassicalWarmStart("projection", projection_num_vectors=4)
    guesses = [
        ws.ClassicalWarmStart("zero"),
        ws.ClassicalWarmStart("previous"),
        ws.ClassicalWarmStart("extrapolation", extrapolation_order=1),
        ws.ClassicalWarmStart("extrapolation", extrapolation_order=2),
        ws.ClassicalWarmStart("projection", projection_num_vectors=4),
        ws.GalerkinCombination([previous, projection]),
        python_guess(),
    ]
    print(f"{args.systems} systems of {args.side ** 2} unknowns, Jacobi-CG to rtol 1e-8")
    print(f"{'guess':34s} {'iterations':>10s} {'per system':>10s} {'guess s':>8s} {'solve s':>8s}")
    for guess in guesses:
        solver = ws.ConjugateGradient(preconditioner="jacobi")
        total, guess_seconds, solve_seconds = 0, 0.0, 0.0
        for A, b in systems:
            x, summary = solver.solve(A, b, warm_start=guess, relative_tolerance=1e-8)
            assert summary.converged, summary.brief_report()
            total += summary.num_iterations
            guess_seconds += summary.guess_time_in_seconds
            solve_seconds += summary.time_in_seconds
        print(f"{guess.name:34s} {total:10d} {total / len(systems):10.1f} {guess_seconds:8.4f} "
              f"{solve_seconds:8.4f}")
    cholmod = ws.Cholmod()
    start = time.perf_counter()
    for A, b in systems:
        _, summary = cholmod.solve(A, b, relative_tolerance=1e-8)
    print(f"{'cholmod(simplicial), direct':34s} {'':10s} {'':10s} {'':8s} "
          f"{time.perf_counter() - start:8.4f}")


if __name__ == "__main__":
    main()
