// Vector and matrix types shared by every part of the warmstart library, and the ABI guard that
// keeps code compiled with other instruction-set flags than the libraries from linking them.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "warmstart/config.h"

// The ABI guard. Eigen's heap alignment and vector width follow the instruction-set flags, and
// every Eigen object that crosses into the libraries carries them: a vector allocated on one side
// and freed on the other with a different EIGEN_MAX_ALIGN_BYTES goes to the wrong allocator and
// crashes far from the cause ("double free or corruption"). warmstart/config.h records what the
// libraries were built with; linking any warmstart:: CMake target adds the same flags.
static_assert(
    EIGEN_MAX_ALIGN_BYTES == WARMSTART_EIGEN_MAX_ALIGN_BYTES &&
        Eigen::internal::packet_traits<double>::size == WARMSTART_EIGEN_DOUBLE_PACKET_SIZE,
    "warmstart ABI mismatch: this translation unit is compiled with EIGEN_MAX_ALIGN_BYTES="
    WARMSTART_STRINGIFY(EIGEN_MAX_ALIGN_BYTES) ", the warmstart libraries were built with "
    "EIGEN_MAX_ALIGN_BYTES=" WARMSTART_STRINGIFY(WARMSTART_EIGEN_MAX_ALIGN_BYTES) " and "
    WARMSTART_STRINGIFY(WARMSTART_EIGEN_DOUBLE_PACKET_SIZE) " doubles per packet ("
    WARMSTART_EIGEN_INSTRUCTION_SETS ") by the compiler flags: " WARMSTART_CODEGEN_FLAGS
    ". Link the CMake target warmstart::warmstart (find_package(warmstart)), which adds those "
    "flags, or compile with them on a machine with the same vector units.");

namespace warmstart {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
/// Compressed row storage: row access for Gauss-Seidel; for a symmetric matrix the same arrays
/// read as compressed columns describe the same matrix (used to hand it to CHOLMOD without copy).
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

}  // namespace warmstart
