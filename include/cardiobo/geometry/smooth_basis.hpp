#pragma once
/// @file geometry/smooth_basis.hpp
/// @brief Smooth fields over the heart that are not tied to its AHA segments: Gaussian bumps
///        centred on nodes spread by farthest-point sampling (Gonzalez 1985), for a refinement of
///        θ past a VAE's decoder that can move any part of an infarct's edge (docs/study.md).

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief @p count bumps (N × count): column k is exp(−‖x − c_k‖² / (2σ²)) with c_k the k-th
///        farthest-point centre (the first the node nearest the nodes' centroid, each next the
///        node farthest from every centre so far) and σ half the mean distance from a centre to
///        its nearest other centre, so that neighbouring bumps overlap at about e^(−1/2).
///        Deterministic. InputError unless 2 ≤ count ≤ the heart's nodes.
MatrixRM smooth_bump_basis(const Heart& heart, long count);

}  // namespace cardiobo
