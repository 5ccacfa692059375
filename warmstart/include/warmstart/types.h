// Vector and matrix types shared by every part of the warmstart library.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace warmstart {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
/// Compressed row storage: row access for Gauss-Seidel; for a symmetric matrix the same arrays
/// read as compressed columns describe the same matrix (used to hand it to CHOLMOD without copy).
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

}  // namespace warmstart
