"""cmake --install puts a working package into <prefix>/lib/python3/dist-packages: it imports from
there (not from the build tree) and solves. The component alone, so that the test needs only the
module built (a plain cmake --install installs it with everything else)."""
import os
import pathlib
import shutil
import subprocess
import sys

from conftest import BINARY_DIR


def test_the_installed_package_imports_and_solves(tmp_path):
    cmake = shutil.which("cmake")
    subprocess.run([cmake, "--install", str(BINARY_DIR), "--prefix", str(tmp_path),
                    "--component", "python"], check=True,
                   capture_output=True)
    package = tmp_path / "lib" / "python3" / "dist-packages"
    assert (package / "warmstart" / "__init__.py").exists()
    code = ("import numpy, scipy.sparse, warmstart; "
            "A = scipy.sparse.diags([1.0, 2.0, 3.0], format='csr'); "
            "x, s = warmstart.ConjugateGradient().solve(A, numpy.ones(3)); "
            "assert s.converged; print(warmstart.__file__)")
    environment = dict(os.environ, PYTHONPATH=str(package))
    output = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                            text=True, env=environment, cwd=tmp_path).stdout
    assert pathlib.Path(output.strip()).is_relative_to(package)
