// The scipy.sparse boundary: format, dtype, shape and symmetry checks, the copy into the library's
// compressed rows, and the warmstart.Matrix class that keeps one such copy for many solves.
#include "matrix_operator.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include <pybind11/numpy.h>

#include "warmstart/option_schema.h"

namespace warmstart_python {
namespace {

// Entries a_ij and a_ji may differ by this much relative to the largest |a|: a matrix assembled
// as B @ B.T in floating point is symmetric only up to the rounding of its sums (a few ulps).
constexpr double kSymmetryRelativeTolerance = 1e-12;

std::string Describe(double value) { return warmstart::FormatNumber(value); }

// The value of entry (row, col) of compressed rows, 0 if not stored (inner indices sorted).
double Entry(const warmstart::SparseMatrix& m, int row, int col) {
  const int* begin = m.innerIndexPtr() + m.outerIndexPtr()[row];
  const int* end = m.innerIndexPtr() + m.outerIndexPtr()[row + 1];
  const int* found = std::lower_bound(begin, end, col);
  if (found == end || *found != col) return 0.0;
  return m.valuePtr()[found - m.innerIndexPtr()];
}

// Empty if symmetric within the tolerance, else where it is not (the first such pair).
std::string SymmetryProblem(const warmstart::SparseMatrix& m) {
  const double* values = m.valuePtr();
  const int nnz = static_cast<int>(m.nonZeros());
  double largest = 0.0;
  for (int k = 0; k < nnz; ++k) {
    if (!std::isfinite(values[k])) return {};  // the solver's finiteness check names this
    largest = std::max(largest, std::abs(values[k]));
  }
  const double tolerance = kSymmetryRelativeTolerance * largest;
  for (int row = 0; row < m.rows(); ++row) {
    for (int k = m.outerIndexPtr()[row]; k < m.outerIndexPtr()[row + 1]; ++k) {
      const int col = m.innerIndexPtr()[k];
      if (col <= row) continue;
      const double mirrored = Entry(m, col, row);
      if (std::abs(values[k] - mirrored) > tolerance) {
        std::ostringstream out;
        out << "matrix is not symmetric: A[" << row << ", " << col << "] = " << Describe(values[k])
            << " but A[" << col << ", " << row << "] = " << Describe(mirrored)
            << " (a solver that needs a symmetric positive definite matrix was asked; declare "
               "structure=\"general\" for Gauss-Seidel on a non-symmetric one)";
        return out.str();
      }
    }
  }
  // Entries below the diagonal without a stored partner above it.
  for (int row = 0; row < m.rows(); ++row) {
    for (int k = m.outerIndexPtr()[row]; k < m.outerIndexPtr()[row + 1]; ++k) {
      const int col = m.innerIndexPtr()[k];
      if (col >= row) continue;
      if (std::abs(values[k] - Entry(m, col, row)) > tolerance) {
        std::ostringstream out;
        out << "matrix is not symmetric: A[" << row << ", " << col << "] = " << Describe(values[k])
            << " but A[" << col << ", " << row << "] = 0 (a solver that needs a symmetric positive "
               "definite matrix was asked; declare structure=\"general\" for Gauss-Seidel on a "
               "non-symmetric one)";
        return out.str();
      }
    }
  }
  return {};
}

// The index arrays as int32 (scipy uses int64 for large matrices; the library's are int).
py::array_t<int32_t> IndexArray(const py::object& array, const char* what) {
  py::array values = py::array::ensure(array);
  if (!values) throw py::type_error(std::string("matrix: ") + what + " is not an array");
  py::array_t<int64_t> wide = py::array_t<int64_t, py::array::forcecast>::ensure(values);
  for (py::ssize_t k = 0; k < wide.size(); ++k) {
    const int64_t v = wide.data()[k];
    if (v < 0 || v > std::numeric_limits<int32_t>::max()) {
      throw py::value_error(std::string("matrix: ") + what + " holds " + std::to_string(v) +
                            ", outside [0, 2^31 - 1] (the library indexes with int)");
    }
  }
  return py::array_t<int32_t, py::array::forcecast>::ensure(values);
}

}  // namespace

warmstart::MatrixStructure ParseStructure(const std::string& name) {
  if (name == "spd") return warmstart::MatrixStructure::kSymmetricPositiveDefinite;
  if (name == "general") return warmstart::MatrixStructure::kGeneral;
  throw py::value_error(warmstart::NotAllowedMessage("structure", name, {"spd", "general"}));
}

MatrixOperator::MatrixOperator(const py::object& matrix, warmstart::MatrixStructure structure)
    : structure_(structure), python_matrix_(matrix) {
  const py::module_ sparse = py::module_::import("scipy.sparse");
  if (!sparse.attr("issparse")(matrix).cast<bool>()) {
    throw py::type_error("matrix: expected a scipy.sparse matrix (CSR), got " +
                         py::str(py::type::of(matrix)).cast<std::string>() +
                         "; convert with scipy.sparse.csr_matrix(A)");
  }
  const py::object numpy = py::module_::import("numpy");
  const py::object dtype = matrix.attr("dtype");
  if (!dtype.equal(numpy.attr("dtype")("float64"))) {
    throw py::type_error("matrix: dtype is " + py::str(dtype).cast<std::string>() +
                         ", expected float64 (convert with A.astype(numpy.float64))");
  }
  const py::tuple shape = matrix.attr("shape");
  const long long rows = shape[0].cast<long long>(), cols = shape[1].cast<long long>();
  if (rows != cols) {
    throw py::value_error("matrix is " + std::to_string(rows) + " x " + std::to_string(cols) +
                          ", must be square");
  }
  if (rows > std::numeric_limits<int32_t>::max() - 1) {
    throw py::value_error("matrix has " + std::to_string(rows) + " rows, more than 2^31 - 2");
  }
  // CSR with sorted, unique column indices; tocsr() and copy() leave the caller's matrix alone.
  py::object csr = matrix.attr("format").cast<std::string>() == "csr" ? matrix
                                                                       : matrix.attr("tocsr")();
  if (!csr.attr("has_canonical_format").cast<bool>()) {
    csr = csr.attr("copy")();
    csr.attr("sum_duplicates")();
  }
  const py::array_t<int32_t> indptr = IndexArray(csr.attr("indptr"), "indptr");
  const py::array_t<int32_t> indices = IndexArray(csr.attr("indices"), "indices");
  const py::array_t<double, py::array::c_style> data =
      py::array_t<double, py::array::c_style>::ensure(csr.attr("data"));
  const int n = static_cast<int>(rows);
  const int nnz = static_cast<int>(indices.size());
  if (indptr.size() != n + 1 || data.size() != nnz || indptr.data()[0] != 0 ||
      indptr.data()[n] != nnz) {
    throw py::value_error("matrix: inconsistent CSR arrays (indptr, indices, data)");
  }
  for (int row = 0; row < n; ++row) {
    if (indptr.data()[row + 1] < indptr.data()[row]) {
      throw py::value_error("matrix: indptr decreases at row " + std::to_string(row));
    }
  }
  for (int k = 0; k < nnz; ++k) {
    if (indices.data()[k] >= n) {
      throw py::value_error("matrix: column index " + std::to_string(indices.data()[k]) +
                            " is outside [0, " + std::to_string(n) + ")");
    }
  }
  matrix_.resize(n, n);
  matrix_.resizeNonZeros(nnz);
  std::copy(indptr.data(), indptr.data() + n + 1, matrix_.outerIndexPtr());
  std::copy(indices.data(), indices.data() + nnz, matrix_.innerIndexPtr());
  std::copy(data.data(), data.data() + nnz, matrix_.valuePtr());
  if (structure_ == warmstart::MatrixStructure::kSymmetricPositiveDefinite) {
    if (const std::string problem = SymmetryProblem(matrix_); !problem.empty()) {
      throw py::value_error(problem);
    }
  }
}

MatrixOperator::~MatrixOperator() = default;

std::shared_ptr<const MatrixOperator> ToOperator(const py::object& matrix,
                                                 const std::string& structure) {
  if (py::isinstance<MatrixOperator>(matrix)) {
    std::shared_ptr<const MatrixOperator> op = matrix.cast<std::shared_ptr<MatrixOperator>>();
    if (!structure.empty() && ParseStructure(structure) != op->structure()) {
      throw py::value_error("structure=\"" + structure +
                            "\" disagrees with the warmstart.Matrix, which was built with another");
    }
    return op;
  }
  return std::make_shared<const MatrixOperator>(
      matrix, ParseStructure(structure.empty() ? "spd" : structure));
}

py::object PythonMatrixOf(const warmstart::LinearOperator& op) {
  if (const auto* ours = dynamic_cast<const MatrixOperator*>(&op)) return ours->python_matrix();
  return py::none();
}

void BindMatrix(py::module_& module) {
  py::class_<MatrixOperator, std::shared_ptr<MatrixOperator>>(
      module, "Matrix",
      "A scipy.sparse matrix copied once into the library's storage and checked (square, float64, "
      "symmetric when structure is \"spd\"), for many solves with the same matrix.")
      .def(py::init([](const py::object& matrix, const std::string& structure) {
             return std::make_shared<MatrixOperator>(matrix, ParseStructure(structure));
           }),
           py::arg("matrix"), py::arg("structure") = "spd")
      .def_property_readonly("shape",
                             [](const MatrixOperator& m) { return py::make_tuple(m.rows(), m.cols()); })
      .def_property_readonly("structure",
                             [](const MatrixOperator& m) {
                               return m.structure() ==
                                              warmstart::MatrixStructure::kSymmetricPositiveDefinite
                                          ? "spd"
                                          : "general";
                             })
      .def_property_readonly("matrix", &MatrixOperator::python_matrix,
                             "The scipy matrix it was built from.")
      .def("__repr__", [](const MatrixOperator& m) {
        return "warmstart.Matrix(" + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
               ", " + std::to_string(m.sparse_matrix()->nonZeros()) + " entries)";
      });
}

}  // namespace warmstart_python
