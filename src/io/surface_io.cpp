// Surface meshes (.obj, .ply, .vtk): read_surface and write_surface, which choose the format by
// the extension (the formats themselves: surface_obj.cpp, surface_ply.cpp, surface_vtk.cpp).

#include <filesystem>
#include <string>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/surface_io.hpp"
#include "io/surface_formats.hpp"
#include "io/text_fields.hpp"

namespace cardiobo {

namespace {

namespace fs = std::filesystem;
using surface_formats::format_obj;
using surface_formats::format_ply;
using surface_formats::format_vtk;
using surface_formats::lowercase;
using surface_formats::parse_obj;
using surface_formats::parse_ply;
using surface_formats::parse_vtk;
using text::read_whole_file;

constexpr const char* accepted_surface_extensions = ".obj, .ply, .vtk";

std::string surface_extension(const std::string& path) {
  return lowercase(fs::path(path).extension().string());
}

}  // namespace

TriangleMesh read_surface(const std::string& path) {
  const std::string extension = surface_extension(path);
  if (extension != ".obj" && extension != ".ply" && extension != ".vtk") {
    throw FileError(path + ": unknown surface format '" + extension + "' (accepted: " +
                    accepted_surface_extensions + ")");
  }
  const std::string content = read_whole_file(path);
  TriangleMesh mesh = extension == ".obj"   ? parse_obj(path, content)
                      : extension == ".ply" ? parse_ply(path, content)
                                            : parse_vtk(path, content);
  validate_surface(mesh, path);
  return mesh;
}

void write_surface(const std::string& path, const TriangleMesh& mesh) {
  const std::string extension = surface_extension(path);
  if (extension != ".obj" && extension != ".ply" && extension != ".vtk") {
    throw FileError(path + ": unknown surface format '" + extension + "' (accepted: " +
                    accepted_surface_extensions + ")");
  }
  // A mesh that read_surface would refuse is refused here, so every file written reads back.
  validate_surface(mesh, path);
  const std::string text = extension == ".obj"   ? format_obj(mesh)
                           : extension == ".ply" ? format_ply(mesh)
                                                 : format_vtk(mesh);
  write_text_file_atomically(path, text);
}

}  // namespace cardiobo
