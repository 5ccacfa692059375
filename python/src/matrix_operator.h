// A scipy.sparse matrix as a warmstart::LinearOperator: copied once into the library's compressed
// row storage (checked: square, float64, valid indices, symmetric when declared SPD), with the
// Python object kept so that Python guesses receive the matrix they were given.
#pragma once

#include <memory>
#include <string>

#include <pybind11/pybind11.h>

#include "warmstart/linear_operator.h"

namespace warmstart_python {

namespace py = pybind11;

/// The operator of one Python matrix. Immutable after construction, so solves may share it
/// without the GIL.
class MatrixOperator final : public warmstart::LinearOperator {
 public:
  /// Raises TypeError (not a scipy.sparse matrix, dtype not float64) or ValueError (not square,
  /// not symmetric while `structure` is SPD, more than 2^31 - 1 entries). Any scipy.sparse format
  /// is accepted (converted to CSR; duplicates summed) and `matrix` itself is never modified.
  MatrixOperator(const py::object& matrix, warmstart::MatrixStructure structure);
  ~MatrixOperator() override;

  int rows() const override { return static_cast<int>(matrix_.rows()); }
  int cols() const override { return static_cast<int>(matrix_.cols()); }
  warmstart::MatrixStructure structure() const override { return structure_; }
  void Apply(const Eigen::Ref<const warmstart::Vector>& x,
             Eigen::Ref<warmstart::Vector> y) const override {
    view_.Apply(x, y);
  }
  bool Diagonal(warmstart::Vector* diagonal) const override { return view_.Diagonal(diagonal); }
  bool BlockDiagonal(int block_size, std::vector<warmstart::Matrix>* blocks) const override {
    return view_.BlockDiagonal(block_size, blocks);
  }
  const warmstart::SparseMatrix* sparse_matrix() const override { return &matrix_; }

  /// The matrix as the caller gave it (for Python guesses; use with the GIL held).
  const py::object& python_matrix() const { return python_matrix_; }

 private:
  warmstart::SparseMatrix matrix_;
  warmstart::MatrixStructure structure_;
  warmstart::SparseMatrixOperator view_{matrix_, structure_};
  py::object python_matrix_;
};

/// "spd" or "general"; ValueError with the allowed values otherwise.
warmstart::MatrixStructure ParseStructure(const std::string& name);

/// The operator of `matrix`: itself if it already is a warmstart.Matrix (then `structure` must be
/// empty or agree), else a new one over the scipy matrix (structure "spd" when empty).
std::shared_ptr<const MatrixOperator> ToOperator(const py::object& matrix,
                                                 const std::string& structure);

/// The Python matrix behind `op` if it is a MatrixOperator, else None (GIL held).
py::object PythonMatrixOf(const warmstart::LinearOperator& op);

void BindMatrix(py::module_& module);

}  // namespace warmstart_python
