#pragma once
/// @file support/types.hpp
/// @brief Dense array types shared by the modules. Row-major so that an N×3 array maps one-to-one
///        onto an N×3 HDF5 dataset and onto the x,y,z triples of text mesh formats.

#include <Eigen/Core>
#include <cstdint>

namespace cardiobo {

/// @brief N points, one (x, y, z) row each; lengths in mm unless a name says otherwise.
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// @brief Triangles as three 0-based vertex indices, counter-clockwise seen from outside.
using Triangles = Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// @brief Tetrahedra as four 0-based vertex indices.
using Tetrahedra = Eigen::Matrix<std::int32_t, Eigen::Dynamic, 4, Eigen::RowMajor>;
/// @brief A row-major dense matrix of doubles.
using MatrixRM = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace cardiobo
