// What the binding files share: the registration function of each part of the module, and the
// conversions between numpy arrays and the libraries' vectors that every part checks the same way.
//
// Design note. The module is a box above the libraries, like an app (docs/architecture.md): it
// includes their public headers and adds three things only. (1) The boundary: scipy matrices and
// numpy arrays are checked here (format, dtype, shape, symmetry) and the rest by the libraries'
// own checks, whose messages become the exceptions' text; bad input raises before anything is
// touched. (2) The GIL: every call that may run long (solves, steps, inference) releases it and
// takes a per-object lock instead, and Python callbacks (guesses, encodings) take it back.
// (3) Lifetimes: numpy views of simulator state keep the simulator alive.
#pragma once

#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "warmstart/types.h"

namespace warmstart_python {

namespace py = pybind11;

void BindSolvers(py::module_& module);
void BindWarmStarts(py::module_& module);
void BindNetwork(py::module_& module);
void BindRod(py::module_& module);
/// Into the rod submodule: generate, load_dataset.
void BindDataset(py::module_& rod_module);

/// A 1-D float64 numpy array of any length copied into a vector. Raises TypeError naming `what`
/// for another dtype or a non-array, ValueError for another number of dimensions.
warmstart::Vector VectorFromArray(const py::handle& array, const std::string& what);

/// A copy of `vector` as a new 1-D float64 numpy array.
py::array_t<double> ArrayFromVector(const warmstart::Vector& vector);

}  // namespace warmstart_python
