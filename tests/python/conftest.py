"""Shared fixtures of the Python binding tests: where the build and the sources are, the programs
the tests compare with, and a fixed-seed sequence of SPD systems."""
import os
import pathlib

import numpy as np
import pytest
import scipy.sparse as sp

SOURCE_DIR = pathlib.Path(os.environ.get("WARMSTART_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
BINARY_DIR = pathlib.Path(os.environ.get("WARMSTART_BINARY_DIR", SOURCE_DIR / "build"))


def program(name):
    """A program of the build (bin/); the test fails with how to build it if it is missing."""
    path = BINARY_DIR / "bin" / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build it first (make -C {BINARY_DIR} {name})")
    return str(path)


def spd_sequence(num_systems=6, n=60, seed=7):
    """A slowly varying sequence of SPD systems (a 1-D Laplacian plus a varying positive diagonal,
    with a smoothly moving rhs), the kind warm starts are for. Fixed seed."""
    rng = np.random.default_rng(seed)
    laplacian = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n), format="csr")
    base = rng.uniform(0.05, 0.2, n)
    rhs = rng.standard_normal(n)
    direction = rng.standard_normal(n)
    systems = []
    for k in range(num_systems):
        A = (laplacian + sp.diags(base * (1.0 + 0.01 * k))).tocsr()
        A.sort_indices()
        b = rhs + 0.02 * k * direction
        systems.append((A, b))
    return systems


@pytest.fixture
def systems():
    return spd_sequence()
