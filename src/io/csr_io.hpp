#pragma once
// Sparse matrices in HDF5 as scipy-compatible CSR groups (indptr, indices, data + shape), shared by
// the prepared-heart file and the benchmark problem export.

#include <string>

#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/forward/meshfree.hpp"

namespace cardiobo {

/// Writes @p matrix as the CSR group @p group.
void write_csr(h5::File& file, const std::string& group, const SparseMatrixRM& matrix);

/// Reads the n×n CSR group @p group, FileError naming the dataset when it is inconsistent.
SparseMatrixRM read_csr(const h5::File& file, const std::string& group, long n);

}  // namespace cardiobo
