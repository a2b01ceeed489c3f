#pragma once
/// @file geometry/tet_mesh.hpp
/// @brief A tetrahedral mesh with element tags and fibres, laid out as openCARP stores one: what a
///        heart is imported from (heart_from_mesh) and exported as (to_opencarp), and what
///        io/opencarp.hpp reads and writes.

#include <cstdint>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A tetrahedral mesh, in the units of its source (openCARP's files: µm).
struct TetMesh {
  Points points;                      ///< N×3 node coordinates
  Tetrahedra tets;                    ///< M×4 node indices (0-based, as in the files)
  std::vector<std::int32_t> tags;     ///< M element tags (region labels)
  Points fibres;                      ///< M×3 fibre direction per element; 0 rows when none (no .lon)
  Points sheets;                      ///< M×3 sheet direction per element; 0 rows unless the .lon has 2 directions
};

}  // namespace cardiobo
