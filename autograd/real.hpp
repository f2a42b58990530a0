// The scalar type and the dense matrix types every numeric part of suhmo is written in.
//
// `Real` is chosen at compile time (SUHMO_REAL=float or double): CMake builds the same sources
// twice, into the inline namespaces suhmo::real_f32 and suhmo::real_f64, so float32 (training)
// and float64 (gradient checks) code can coexist in one program without clashing symbols.
#pragma once

#include <Eigen/Core>

#ifndef SUHMO_REAL
#define SUHMO_REAL float
#endif
#ifndef SUHMO_REAL_NS
#define SUHMO_REAL_NS real_f32
#endif

#define SUHMO_BEGIN namespace suhmo { inline namespace SUHMO_REAL_NS {
#define SUHMO_END } }

SUHMO_BEGIN

using Real = SUHMO_REAL;
using Index = Eigen::Index;
/// Every tensor is rank 2 and row-major, so C-order bytes (NumPy, PyTorch) map onto it 1:1.
using Mat = Eigen::Matrix<Real, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatMap = Eigen::Map<Mat>;
using ConstMatMap = Eigen::Map<const Mat>;
using RowVec = Eigen::Matrix<Real, 1, Eigen::Dynamic>;

SUHMO_END
