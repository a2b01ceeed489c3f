#pragma once
/// @file io/opencarp.hpp
/// @brief openCARP text mesh formats: .pts (nodes), .elem (elements with tags), .lon (fibres per
///        element), .vtx (node lists), read into and written from a TetMesh (tet_mesh.hpp), in the
///        units of the files. https://opencarp.org/documentation file formats.

#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/geometry/tet_mesh.hpp"

namespace cardiobo {

/// @brief Reads "<base>.pts", and "<base>.elem" and "<base>.lon" when they exist (@p base may
///        also be given with the .pts extension). Elements other than tetrahedra ("Tt") are a
///        FileError naming the file, line and element type. Any index out of range, count
///        mismatch, NaN or malformed line is a FileError "<file>:<line>: problem".
TetMesh read_opencarp(const std::string& base);

/// @brief Writes "<base>.pts", "<base>.elem" (when tets are present) and "<base>.lon" (when fibres
///        are present), each atomically, with full round-trip precision.
void write_opencarp(const std::string& base, const TetMesh& mesh);

/// @brief Reads an openCARP .vtx node list (count line, "intra"/"extra" line, one index a line).
std::vector<std::int32_t> read_vtx(const std::string& path);

/// @brief Writes an openCARP .vtx node list ("intra" domain), atomically.
void write_vtx(const std::string& path, const std::vector<std::int32_t>& nodes);

}  // namespace cardiobo
