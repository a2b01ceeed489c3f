// The CPU simulator's row blocks (src/cpu/row_blocks.hpp) against the CSR product summed row by row
// in ascending column order, one rounded product and one rounded addition each (this file is built
// without floating-point contraction, like the simulator): the two must agree bit for bit, for every
// field count the blocks take, on a matrix whose rows differ in length and whose last block is short.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <array>
#include <utility>
#include <stdexcept>
#include <vector>

#include "cpu/row_blocks.hpp"

namespace cardiobo::cpu {
namespace {

struct Csr {
  long rows = 0;
  std::vector<std::int32_t> row_start, column;
  std::vector<double> value;
};

/// A radius graph over random points in a thin box, in their random order (rows of 1 to ~40
/// non-zeros, each sorted by column); values of both signs. printed seed: 17
Csr random_operator(long n) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> x(0.0, 12.0), z(0.0, 3.0), value(-2.0, 2.0);
  std::vector<std::array<double, 3>> points(static_cast<size_t>(n));
  for (auto& p : points) p = {x(rng), x(rng), z(rng)};
  Csr a;
  a.rows = n;
  a.row_start.push_back(0);
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < n; ++j) {
      const auto& p = points[static_cast<size_t>(i)];
      const auto& q = points[static_cast<size_t>(j)];
      if (std::hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]) < 3.5) {
        a.column.push_back(static_cast<std::int32_t>(j));
        a.value.push_back(value(rng));
      }
    }
    a.row_start.push_back(static_cast<std::int32_t>(a.column.size()));
  }
  return a;
}

template <class Scalar, long F>
void expect_blocks_equal_csr(const Csr& a) {
  std::vector<Scalar> value(a.value.begin(), a.value.end());
  const RowBlocks<Scalar> blocks(a.rows, a.row_start.data(), a.column.data(), value.data());
  // u node-major (F fields of a node side by side), with exact zeros of both signs among them.
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<Scalar> u(static_cast<size_t>(a.rows * F));
  for (size_t k = 0; k < u.size(); ++k) u[k] = k % 11 == 0 ? Scalar(0) : k % 13 == 0 ? -Scalar(0) : Scalar(uniform(rng));
  // The rows from 8 on (a block boundary) into an output of stride F + 1, so that the offsets and
  // strides are used as given.
  const long i0 = RowBlocks<Scalar>::kRows, out_stride = F + 1;
  std::vector<Scalar> out(static_cast<size_t>((a.rows - i0) * out_stride), Scalar(-7));
  blocks.template multiply<F>(u.data(), F, i0, a.rows, out.data(), out_stride);
  for (long i = i0; i < a.rows; ++i) {
    for (long f = 0; f < F; ++f) {
      Scalar sum = 0;
      for (std::int32_t k = a.row_start[static_cast<size_t>(i)]; k < a.row_start[static_cast<size_t>(i + 1)]; ++k) {
        const Scalar product = value[static_cast<size_t>(k)] * u[static_cast<size_t>(a.column[static_cast<size_t>(k)] * F + f)];
        sum = sum + product;
      }
      const Scalar got = out[static_cast<size_t>((i - i0) * out_stride + f)];
      ASSERT_EQ(got, sum) << "row " << i << " field " << f << " of " << F;
      ASSERT_EQ(std::signbit(got), std::signbit(sum)) << "row " << i << " field " << f << " of " << F;
    }
    EXPECT_EQ(out[static_cast<size_t>((i - i0) * out_stride + F)], Scalar(-7)) << "row " << i << ": written past F";
  }
}

template <class Scalar, long... F>
void expect_every_field_count(const Csr& a, std::integer_sequence<long, F...>) {
  (expect_blocks_equal_csr<Scalar, F + 1>(a), ...);
}

TEST(RowBlocks, EveryFieldCountEqualsTheCsrSumBitForBitInFloatAndDouble) {
  const Csr a = random_operator(83);  // ten blocks of 8 and a last of 3
  long shortest = a.rows, longest = 0;
  for (long i = 0; i < a.rows; ++i) {
    shortest = std::min<long>(shortest, a.row_start[static_cast<size_t>(i + 1)] - a.row_start[static_cast<size_t>(i)]);
    longest = std::max<long>(longest, a.row_start[static_cast<size_t>(i + 1)] - a.row_start[static_cast<size_t>(i)]);
  }
  ASSERT_LT(shortest * 3, longest) << "the rows should differ in length";
  expect_every_field_count<float>(a, std::make_integer_sequence<long, RowBlocks<float>::kMaxFields>{});
  expect_every_field_count<double>(a, std::make_integer_sequence<long, RowBlocks<double>::kMaxFields>{});
}

TEST(RowBlocks, ARowNotSortedByColumnIsRefused) {
  const std::vector<std::int32_t> row_start{0, 1, 3}, column{0, 1, 0};
  const std::vector<float> value{1.0f, 2.0f, 3.0f};
  EXPECT_THROW(RowBlocks<float>(2, row_start.data(), column.data(), value.data()), std::logic_error);
}

}  // namespace
}  // namespace cardiobo::cpu
