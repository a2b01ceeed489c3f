#pragma once
/// @file opencarp.hpp
/// @brief openCARP text mesh formats: .pts (nodes), .elem (elements with tags), .lon (fibres per
///        element), .vtx (node lists). https://opencarp.org/documentation file formats.

#include <string>
#include <vector>

#include "cardiobo/types.hpp"

namespace cardiobo {

/// @brief A tetrahedral openCARP mesh, in the units of the files (openCARP uses µm).
struct OpenCarpMesh {
  Points points;                      ///< N×3 node coordinates
  Tetrahedra tets;                    ///< M×4 node indices (0-based, as in the files)
  std::vector<std::int32_t> tags;     ///< M element tags (region labels)
  Points fibres;                      ///< M×3 fibre direction per element; 0 rows when no .lon
  Points sheets;                      ///< M×3 sheet direction per element; 0 rows unless the .lon has 2 directions
};

/// @brief Reads "<base>.pts", and "<base>.elem" and "<base>.lon" when they exist (@p base may
///        also be given with the .pts extension). Elements other than tetrahedra ("Tt") are a
///        FileError naming the file, line and element type. Any index out of range, count
///        mismatch, NaN or malformed line is a FileError "<file>:<line>: problem".
OpenCarpMesh read_opencarp(const std::string& base);

/// @brief Writes "<base>.pts", "<base>.elem" (when tets are present) and "<base>.lon" (when fibres
///        are present), each atomically, with full round-trip precision.
void write_opencarp(const std::string& base, const OpenCarpMesh& mesh);

/// @brief Reads an openCARP .vtx node list (count line, "intra"/"extra" line, one index a line).
std::vector<std::int32_t> read_vtx(const std::string& path);

/// @brief Writes an openCARP .vtx node list ("intra" domain), atomically.
void write_vtx(const std::string& path, const std::vector<std::int32_t>& nodes);

}  // namespace cardiobo
