// The extension module warmstart._core: registers the parts (matrix, solvers, warm starts, network,
// rod simulator) and the numpy conversions they share. The package's __init__.py re-exports it.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "matrix_operator.h"

namespace warmstart_python {

warmstart::Vector VectorFromArray(const py::handle& object, const std::string& what) {
  if (!py::isinstance<py::array>(object)) {
    throw py::type_error(what + ": expected a numpy array of float64, got " +
                         py::str(py::type::of(object)).cast<std::string>());
  }
  const py::array array = py::reinterpret_borrow<py::array>(object);
  if (!array.dtype().equal(py::dtype::of<double>())) {
    throw py::type_error(what + ": dtype is " + py::str(array.dtype()).cast<std::string>() +
                         ", expected float64 (convert with .astype(numpy.float64))");
  }
  if (array.ndim() != 1) {
    throw py::value_error(what + ": expected a 1-D array, got shape " +
                          py::str(array.attr("shape")).cast<std::string>());
  }
  const auto values = py::array_t<double>::ensure(array);  // any strides
  warmstart::Vector vector(values.size());
  const auto view = values.unchecked<1>();
  for (py::ssize_t i = 0; i < values.size(); ++i) vector[i] = view(i);
  return vector;
}

py::array_t<double> ArrayFromVector(const warmstart::Vector& vector) {
  return py::array_t<double>(static_cast<py::ssize_t>(vector.size()), vector.data());
}

}  // namespace warmstart_python

PYBIND11_MODULE(_core, module) {
  namespace wp = warmstart_python;
  namespace py = pybind11;
  module.doc() = "warmstart: linear solvers with warm starts, the graph network and the rod "
                 "simulator (C++), for numpy and scipy. See docs/python.md.";
  wp::BindMatrix(module);
  wp::BindSolvers(module);
  wp::BindWarmStarts(module);
  wp::BindNetwork(module);
  wp::BindRod(module);
  py::module_ rod_module = module.attr("rod");
  wp::BindDataset(rod_module);
}
