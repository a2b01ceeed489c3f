// A heart from a real tetrahedral mesh (openCARP .pts/.elem/.lon, read by io/opencarp.hpp): regions
// from element tags, the LV frame by principal axes, transmural depth from distances to the
// classified surfaces, fibres from the .lon or by the helix rule, and the same AHA segment rule as
// the generator (docs/geometry.md).

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

constexpr std::int32_t kLvTag = 1, kRvTag = 2, kSeptumTag = 3;

Region region_of_tag(std::int32_t tag, const ImportConfig& config, const std::string& elem_file) {
  auto has = [tag](const std::vector<std::int32_t>& tags) { return std::find(tags.begin(), tags.end(), tag) != tags.end(); };
  if (has(config.septum_tags)) return Region::Septum;
  if (has(config.rv_tags)) return Region::RV;
  if (has(config.lv_tags)) return Region::LV;
  throw InputError(elem_file + ": element tag " + std::to_string(tag) +
                   " is in none of import.lv_tags, import.rv_tags, import.septum_tags");
}

Points element_centroids(const Points& nodes, const Tetrahedra& tets) {
  Points centroids(tets.rows(), 3);
  for (long t = 0; t < tets.rows(); ++t) {
    centroids.row(t) = 0.25 * (nodes.row(tets(t, 0)) + nodes.row(tets(t, 1)) + nodes.row(tets(t, 2)) + nodes.row(tets(t, 3)));
  }
  return centroids;
}

/// Normals within ~30° of the long axis count as facing the base.
constexpr double kBaseCosine = 0.866;

struct BoundaryFace {
  std::array<std::int32_t, 3> nodes;
  long tet;
};

/// Faces of exactly one tetrahedron, oriented away from it.
std::vector<BoundaryFace> boundary_faces(const Points& nodes, const Tetrahedra& tets) {
  std::map<std::array<std::int32_t, 3>, std::pair<int, BoundaryFace>> faces;
  static constexpr int kFace[4][4] = {{0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 3, 1}, {1, 2, 3, 0}};
  for (long t = 0; t < tets.rows(); ++t) {
    for (const auto& f : kFace) {
      BoundaryFace face{{tets(t, f[0]), tets(t, f[1]), tets(t, f[2])}, t};
      const Eigen::Vector3d a = nodes.row(face.nodes[0]), b = nodes.row(face.nodes[1]), c = nodes.row(face.nodes[2]);
      const Eigen::Vector3d opposite = nodes.row(tets(t, f[3]));
      if ((b - a).cross(c - a).dot(opposite - a) > 0.0) std::swap(face.nodes[1], face.nodes[2]);
      std::array<std::int32_t, 3> key = face.nodes;
      std::sort(key.begin(), key.end());
      auto [it, inserted] = faces.emplace(key, std::make_pair(1, face));
      if (!inserted) ++it->second.first;
    }
  }
  std::vector<BoundaryFace> boundary;
  for (const auto& [key, entry] : faces) {
    if (entry.first == 1) boundary.push_back(entry.second);
  }
  return boundary;
}

/// The LV frame of an imported heart from its LV cavity, a cup open at the base: the long axis is
/// the principal axis of the LV endocardial nodes (the cavity is longer than it is wide), pointing
/// to the wider end (the base); x towards the RV nodes' centroid; origin at the LV nodes' centroid.
HeartFrame frame_from_cavity(const Points& nodes, const std::vector<std::uint8_t>& region,
                             const std::vector<long>& lv_endo) {
  if (lv_endo.size() < 10) throw InputError("imported heart: found too few LV endocardial nodes to place the long axis");
  Eigen::Vector3d cavity_centre = Eigen::Vector3d::Zero();
  for (long i : lv_endo) cavity_centre += nodes.row(i).transpose();
  cavity_centre /= static_cast<double>(lv_endo.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (long i : lv_endo) {
    const Eigen::Vector3d d = nodes.row(i).transpose() - cavity_centre;
    covariance += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  Eigen::Vector3d z = eigen.eigenvectors().col(2);
  // Mean distance from the axis over the top and bottom sixths of the cavity: the base is wider.
  std::vector<std::pair<double, double>> height_radius;
  for (long i : lv_endo) {
    const Eigen::Vector3d d = nodes.row(i).transpose() - cavity_centre;
    height_radius.emplace_back(d.dot(z), (d - d.dot(z) * z).norm());
  }
  std::sort(height_radius.begin(), height_radius.end());
  const size_t sixth = std::max<size_t>(1, height_radius.size() / 6);
  double radius_low = 0.0, radius_high = 0.0;
  for (size_t k = 0; k < sixth; ++k) {
    radius_low += height_radius[k].second;
    radius_high += height_radius[height_radius.size() - 1 - k].second;
  }
  if (radius_low > radius_high) z = -z;

  std::vector<long> lv, rv;
  for (long i = 0; i < nodes.rows(); ++i) {
    (region[static_cast<size_t>(i)] == static_cast<std::uint8_t>(Region::RV) ? rv : lv).push_back(i);
  }
  if (lv.size() < 10 || rv.empty()) throw InputError("imported heart: needs LV and RV nodes (check the element tags)");
  Eigen::Vector3d lv_centroid = Eigen::Vector3d::Zero(), rv_centroid = Eigen::Vector3d::Zero();
  for (long i : lv) lv_centroid += nodes.row(i).transpose();
  for (long i : rv) rv_centroid += nodes.row(i).transpose();
  lv_centroid /= static_cast<double>(lv.size());
  rv_centroid /= static_cast<double>(rv.size());
  Eigen::Vector3d x = rv_centroid - lv_centroid;
  x = (x - x.dot(z) * z).normalized();
  HeartFrame frame;
  frame.axes.col(0) = x;
  frame.axes.col(1) = z.cross(x);
  frame.axes.col(2) = z;
  frame.origin = lv_centroid;
  frame.anterior_sign = frame.axes(1, 1) >= 0.0 ? 1.0 : -1.0;
  return frame;
}

double median_spacing(const Points& nodes, const KdTree& tree) {
  std::vector<double> distances;
  const long stride = std::max<long>(1, nodes.rows() / 2000);
  for (long i = 0; i < nodes.rows(); i += stride) {
    auto found = tree.k_nearest(nodes.row(i).transpose(), 2);
    if (found.size() == 2) distances.push_back(std::sqrt(found[1].second));
  }
  std::nth_element(distances.begin(), distances.begin() + static_cast<long>(distances.size() / 2), distances.end());
  return distances.empty() ? 0.0 : distances[distances.size() / 2];
}

}  // namespace

namespace {

/// InputError naming @p pts_file when no element has volume (the nodes coincide, or lie on a line
/// or a plane: nothing downstream — normals, rays, depths — is defined); warnings for flat
/// elements among good ones and for nodes that share their coordinates with another.
void require_volume(const Points& nodes, const Tetrahedra& tets, const std::string& pts_file) {
  const Eigen::Vector3d extent = nodes.colwise().maxCoeff() - nodes.colwise().minCoeff();
  const double diagonal = extent.norm();
  // A tetrahedron under 1e-12 of the box's diagonal cubed is flat to rounding.
  const double flat = 1e-12 * diagonal * diagonal * diagonal;
  long flat_elements = 0;
  for (long t = 0; t < tets.rows(); ++t) {
    const Eigen::Vector3d a = nodes.row(tets(t, 0)).transpose();
    const Eigen::Matrix3d edges = (Eigen::Matrix3d() << nodes.row(tets(t, 1)).transpose() - a,
                                   nodes.row(tets(t, 2)).transpose() - a, nodes.row(tets(t, 3)).transpose() - a)
                                      .finished();
    flat_elements += !(std::abs(edges.determinant()) / 6.0 > flat);
  }
  if (flat_elements == tets.rows()) {
    throw InputError(fmt::format("{}: the mesh has no volume: all {} elements are flat (the {} nodes span {:.3g} × "
                                 "{:.3g} × {:.3g} mm: they coincide, or lie on a line or a plane)",
                                 pts_file, tets.rows(), nodes.rows(), extent.x(), extent.y(), extent.z()));
  }
  if (flat_elements > 0) spdlog::warn("{}: {} of {} elements are flat (zero volume)", pts_file, flat_elements, tets.rows());
  std::vector<long> order(static_cast<size_t>(nodes.rows()));
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<long>(i);
  auto row = [&](long i) { return std::array<double, 3>{nodes(i, 0), nodes(i, 1), nodes(i, 2)}; };
  std::sort(order.begin(), order.end(), [&](long a, long b) { return row(a) < row(b); });
  long duplicates = 0;
  for (size_t k = 1; k < order.size(); ++k) duplicates += row(order[k]) == row(order[k - 1]);
  if (duplicates > 0) {
    spdlog::warn("{}: {} node(s) share their coordinates with another node (a mesh with duplicated points?)", pts_file,
                 duplicates);
  }
}

}  // namespace

Heart heart_from_mesh(const TetMesh& mesh, const ImportConfig& config, const FibreRule& rule) {
  const std::string base = config.heart_mesh.size() > 4 && config.heart_mesh.substr(config.heart_mesh.size() - 4) == ".pts"
                               ? config.heart_mesh.substr(0, config.heart_mesh.size() - 4)
                               : config.heart_mesh;
  const std::string elem_file = base + ".elem";
  if (mesh.tets.rows() == 0) {
    throw InputError(elem_file + ": required to import a heart (its element tags give LV, RV and septum)");
  }
  const double scale = config.heart_units == "um" ? 1e-3 : 1.0;
  Heart heart;
  heart.nodes = mesh.points * scale;
  heart.tets = mesh.tets;
  const long n = heart.nodes.rows();
  require_volume(heart.nodes, heart.tets, base + ".pts");

  // Regions: majority over incident elements; nodes in no element take the nearest element's.
  std::vector<std::array<int, 3>> votes(static_cast<size_t>(n), {0, 0, 0});
  std::vector<Region> element_region(static_cast<size_t>(mesh.tets.rows()));
  for (long t = 0; t < mesh.tets.rows(); ++t) {
    element_region[static_cast<size_t>(t)] = region_of_tag(mesh.tags[static_cast<size_t>(t)], config, elem_file);
    for (int c = 0; c < 4; ++c) ++votes[static_cast<size_t>(mesh.tets(t, c))][static_cast<int>(element_region[static_cast<size_t>(t)])];
  }
  const Points centroids = element_centroids(heart.nodes, heart.tets);
  const KdTree centroid_tree(centroids);
  heart.region.assign(static_cast<size_t>(n), 0);
  std::vector<long> nearest_element(static_cast<size_t>(n), -1);
  for (long i = 0; i < n; ++i) {
    const auto& v = votes[static_cast<size_t>(i)];
    if (v[0] + v[1] + v[2] == 0) {
      nearest_element[static_cast<size_t>(i)] = centroid_tree.nearest(heart.nodes.row(i).transpose()).first;
      heart.region[static_cast<size_t>(i)] = static_cast<std::uint8_t>(element_region[static_cast<size_t>(nearest_element[static_cast<size_t>(i)])]);
    } else {
      heart.region[static_cast<size_t>(i)] = static_cast<std::uint8_t>(std::max_element(v.begin(), v.end()) - v.begin());
    }
  }

  const KdTree node_tree(heart.nodes);
  heart.spacing_mm = median_spacing(heart.nodes, node_tree);

  // Surfaces: a boundary face is endocardial when a ray along its outward normal meets the mesh
  // again (it faces a cavity; which one is told by the wall the ray lands on), outward otherwise.
  const std::vector<BoundaryFace> faces = boundary_faces(heart.nodes, heart.tets);
  TriangleMesh boundary;
  boundary.vertices = heart.nodes;
  boundary.triangles.resize(static_cast<long>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) boundary.triangles(static_cast<long>(f), c) = faces[f].nodes[c];
  }
  enum Surface { LvEndo, RvEndo, Epi, Base, Void };
  std::vector<Surface> kind(faces.size(), Epi);
  Points normals(static_cast<long>(faces.size()), 3), centres(static_cast<long>(faces.size()), 3);
  std::vector<double> areas(faces.size());
  for (long f = 0; f < static_cast<long>(faces.size()); ++f) {
    const Eigen::Vector3d a = heart.nodes.row(faces[f].nodes[0]), b = heart.nodes.row(faces[f].nodes[1]),
                          c = heart.nodes.row(faces[f].nodes[2]);
    normals.row(f) = triangle_normal(boundary, f).transpose();
    centres.row(f) = ((a + b + c) / 3.0).transpose();
    areas[static_cast<size_t>(f)] = 0.5 * (b - a).cross(c - a).norm();
  }
  // A jagged boundary (a clipped lattice, a coarse segmentation) has face normals far from the
  // surface's: cast along the area-weighted mean normal of the faces within two spacings. A ray
  // that meets the mesh again within two spacings has found a void inside the wall or a
  // neighbouring step, not a cavity: such faces belong to no surface.
  // The septum lies between the two cavities and has no epicardium: a septal face on its RV side
  // whose ray leaves the mesh has passed through a gap in, or beside, an RV free wall too thin to
  // be meshed whole (a wall under about two spacings gets few or no elements). Such faces are Epi
  // until the frame and the base are known, and then RV endocardium when they face away from the
  // long axis (see below).
  std::vector<std::uint8_t> septal_ray_leaves(faces.size(), 0);
  const KdTree centre_tree(centres);
  const double reach = 2.0 * heart.spacing_mm;
  Points smooth_normals(normals.rows(), 3);
  Progress progress("classifying boundary faces", static_cast<long>(faces.size()), "faces");
#pragma omp parallel for schedule(dynamic, 64)
  for (long f = 0; f < static_cast<long>(faces.size()); ++f) {
    progress.advance();
    const Eigen::Vector3d centre = centres.row(f).transpose();
    Eigen::Vector3d smooth = Eigen::Vector3d::Zero();
    for (const auto& [g, d2] : centre_tree.within_radius(centre, reach)) {
      smooth += areas[static_cast<size_t>(g)] * normals.row(g).transpose();
    }
    if (smooth.norm() == 0.0) smooth = normals.row(f).transpose();
    if (!(smooth.norm() > 0.0) || !smooth.allFinite()) {
      kind[static_cast<size_t>(f)] = Void;  // a flat face has no direction to look along
      smooth_normals.row(f).setZero();
      continue;
    }
    smooth.normalize();
    smooth_normals.row(f) = smooth.transpose();
    const auto hit = intersect_ray(boundary, centre + 1e-6 * heart.spacing_mm * smooth, smooth);
    const Region own = element_region[static_cast<size_t>(faces[f].tet)];
    if (!hit) {
      septal_ray_leaves[static_cast<size_t>(f)] = own == Region::Septum;
      continue;
    }
    if (hit->distance < reach) {
      kind[static_cast<size_t>(f)] = Void;
      continue;
    }
    const Region across = element_region[static_cast<size_t>(faces[static_cast<size_t>(hit->triangle)].tet)];
    if (own == Region::RV) {
      kind[static_cast<size_t>(f)] = RvEndo;
    } else if (own == Region::LV) {
      kind[static_cast<size_t>(f)] = LvEndo;
    } else {
      // A septal face looks into the RV when its ray lands on the RV free wall.
      kind[static_cast<size_t>(f)] = across == Region::RV ? RvEndo : LvEndo;
    }
  }
  std::set<long> lv_endo_ids;
  for (size_t f = 0; f < faces.size(); ++f) {
    if (kind[f] == LvEndo) lv_endo_ids.insert(faces[f].nodes.begin(), faces[f].nodes.end());
  }
  progress.finish();
  heart.frame = frame_from_cavity(heart.nodes, heart.region, std::vector<long>(lv_endo_ids.begin(), lv_endo_ids.end()));
  // Refine the axis on the base, when the mesh has a flat cut there: the area-weighted mean normal
  // of the outward faces that face up within the top layer (a few passes, as each sharpens the next).
  for (int pass = 0; pass < 3; ++pass) {
    const Eigen::Vector3d up = heart.frame.axes.col(2);
    std::vector<double> heights;
    for (long i = 0; i < n; ++i) {
      if (heart.region[static_cast<size_t>(i)] != static_cast<std::uint8_t>(Region::RV)) heights.push_back(heart.nodes.row(i).dot(up));
    }
    std::sort(heights.begin(), heights.end());
    const double top = heights[heights.size() - 1 - heights.size() / 100];
    Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero();
    for (size_t f = 0; f < faces.size(); ++f) {
      const Eigen::Vector3d normal = normals.row(static_cast<long>(f)).transpose();
      if (kind[f] == Epi && normal.dot(up) > kBaseCosine && centres.row(static_cast<long>(f)).dot(up) > top - 1.5 * heart.spacing_mm) {
        mean_normal += areas[f] * normal;
      }
    }
    if (mean_normal.norm() == 0.0) break;
    const Eigen::Vector3d z = mean_normal.normalized();
    Eigen::Vector3d x = heart.frame.axes.col(0);
    x = (x - x.dot(z) * z).normalized();
    heart.frame.axes.col(0) = x;
    heart.frame.axes.col(1) = z.cross(x);
    heart.frame.axes.col(2) = z;
    heart.frame.anterior_sign = heart.frame.axes(1, 1) >= 0.0 ? 1.0 : -1.0;
  }
  Points local(n, 3);
  for (long i = 0; i < n; ++i) local.row(i) = heart.frame.to_heart(heart.nodes.row(i).transpose()).transpose();
  double base_height = -1e300;
  for (long i = 0; i < n; ++i) {
    if (heart.region[static_cast<size_t>(i)] != static_cast<std::uint8_t>(Region::RV)) base_height = std::max(base_height, local(i, 2));
  }
  heart.base_height_mm = base_height;
  const Eigen::Vector3d axis = heart.frame.axes.col(2);
  for (size_t f = 0; f < faces.size(); ++f) {
    if (kind[f] == Epi && normals.row(static_cast<long>(f)).dot(axis) > kBaseCosine &&
        heart.frame.to_heart(centres.row(static_cast<long>(f)).transpose()).z() > base_height - 1.5 * heart.spacing_mm) {
      kind[f] = Base;
    }
  }
  // A septal face whose ray left the mesh and that is not base: on the RV side (its normal points
  // away from the long axis) it is RV endocardium; on the LV side its ray left through the open
  // base, and it stays Epi as for any other wall.
  long septal_rv_faces = 0;
  for (size_t f = 0; f < faces.size(); ++f) {
    if (!septal_ray_leaves[f] || kind[f] != Epi) continue;
    const Eigen::Vector3d p = heart.frame.to_heart(centres.row(static_cast<long>(f)).transpose());
    const Eigen::Vector3d m = heart.frame.axes.transpose() * smooth_normals.row(static_cast<long>(f)).transpose();
    if (m.x() * p.x() + m.y() * p.y() > 0.0) {
      kind[f] = RvEndo;
      ++septal_rv_faces;
    }
  }
  std::array<std::set<long>, 3> surface_nodes;
  for (size_t f = 0; f < faces.size(); ++f) {
    if (kind[f] == Base || kind[f] == Void) continue;
    for (auto v : faces[f].nodes) surface_nodes[kind[f]].insert(v);
  }
  if (surface_nodes[RvEndo].empty()) {
    // Only RV free-wall faces that look across the RV cavity, and septal faces not facing the LV
    // cavity, give RV endocardium; a free wall without elements and a septum tagged as LV give none.
    long rv_elements = 0, septal_elements = 0, unmeshed = 0;
    for (const Region r : element_region) {
      rv_elements += r == Region::RV;
      septal_elements += r == Region::Septum;
    }
    for (const auto& v : votes) unmeshed += v[0] + v[1] + v[2] == 0;
    throw InputError(fmt::format(
        "{}: found no RV endocardium on the mesh boundary: no boundary face of its {} RV and {} septal elements faces the "
        "RV cavity ({} of {} nodes are in no element); the RV wall is probably thinner than about two mesh spacings "
        "(median spacing {:.1f} mm), or the septum is tagged as LV: mesh the RV wall at least two elements thick (a "
        "cardiobo export: more --nodes) or tag the septum (import.septum_tags)",
        elem_file, rv_elements, septal_elements, unmeshed, n, heart.spacing_mm));
  }
  for (int s = 0; s < 3; ++s) {
    if (surface_nodes[s].empty()) {
      static const char* names[3] = {"LV endocardium", "RV endocardium", "epicardium"};
      throw InputError(elem_file + ": found no " + std::string(names[s]) + " on the mesh boundary");
    }
  }
  spdlog::debug("surfaces: {} LV endocardial, {} RV endocardial, {} epicardial nodes; {} RV endocardial faces are septal "
                "faces whose ray left the mesh", surface_nodes[LvEndo].size(), surface_nodes[RvEndo].size(),
                surface_nodes[Epi].size(), septal_rv_faces);
  auto points_of = [&](const std::set<long>& ids) {
    Points p(static_cast<long>(ids.size()), 3);
    long r = 0;
    for (long id : ids) p.row(r++) = heart.nodes.row(id);
    return p;
  };
  const Points lv_endo = points_of(surface_nodes[LvEndo]), rv_endo = points_of(surface_nodes[RvEndo]),
               epi = points_of(surface_nodes[Epi]);
  const KdTree lv_endo_tree(lv_endo), rv_endo_tree(rv_endo), epi_tree(epi);
  heart.cavity_apex_height_mm = 1e300;
  for (long id : surface_nodes[LvEndo]) heart.cavity_apex_height_mm = std::min(heart.cavity_apex_height_mm, local(id, 2));

  // Depth d_endo / (d_endo + d_epi): 0 on the endocardium, 1 on the epicardium (septum: LV → RV).
  heart.depth.assign(static_cast<size_t>(n), 0.0);
#pragma omp parallel for schedule(static)
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d p = heart.nodes.row(i).transpose();
    const auto region = static_cast<Region>(heart.region[static_cast<size_t>(i)]);
    const double to_endo = std::sqrt((region == Region::RV ? rv_endo_tree : lv_endo_tree).nearest(p).second);
    const double to_epi = std::sqrt((region == Region::Septum ? rv_endo_tree : epi_tree).nearest(p).second);
    heart.depth[static_cast<size_t>(i)] = to_endo + to_epi > 0.0 ? to_endo / (to_endo + to_epi) : 0.0;
  }

  heart.fibres.resize(n, 3);
  if (mesh.fibres.rows() == mesh.tets.rows()) {
    // Per-node fibre: the mean of the incident elements' fibres, each flipped to agree with the
    // first (a fibre and its negative are the same fibre).
    Points sum = Points::Zero(n, 3);
    for (long t = 0; t < mesh.tets.rows(); ++t) {
      const Eigen::Vector3d f = mesh.fibres.row(t).transpose();
      for (int c = 0; c < 4; ++c) {
        const long v = mesh.tets(t, c);
        const Eigen::Vector3d current = sum.row(v).transpose();
        sum.row(v) += (current.dot(f) < 0.0 ? -f : f).transpose();
      }
    }
    for (long i = 0; i < n; ++i) {
      Eigen::Vector3d f = sum.row(i).transpose();
      if (f.norm() == 0.0) {
        const long e = nearest_element[static_cast<size_t>(i)] >= 0 ? nearest_element[static_cast<size_t>(i)]
                                                                      : centroid_tree.nearest(heart.nodes.row(i).transpose()).first;
        f = mesh.fibres.row(e).transpose();
      }
      if (f.norm() == 0.0) throw InputError(base + ".lon: element fibres near node " + std::to_string(i) + " are zero");
      heart.fibres.row(i) = f.normalized().transpose();
    }
  } else {
    // Helix rule on the transmural direction = least-squares gradient of depth over neighbours.
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) {
      const Eigen::Vector3d p = local.row(i).transpose();
      const auto neighbours = node_tree.k_nearest(heart.nodes.row(i).transpose(), 16);
      Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      for (const auto& [j, d2] : neighbours) {
        if (j == i) continue;
        const Eigen::Vector3d dx = local.row(j).transpose() - p;
        normal_matrix += dx * dx.transpose();
        rhs += dx * (heart.depth[static_cast<size_t>(j)] - heart.depth[static_cast<size_t>(i)]);
      }
      Eigen::Vector3d gradient = normal_matrix.ldlt().solve(rhs);
      if (!gradient.allFinite() || gradient.norm() == 0.0) gradient = Eigen::Vector3d(p.x(), p.y(), 0.0);
      const Eigen::Vector3d fibre = rule_based_fibre(gradient.normalized(), heart.depth[static_cast<size_t>(i)], rule);
      heart.fibres.row(i) = (heart.frame.axes * fibre).transpose();
    }
  }
  heart.segment = assign_segments(local, heart.region, heart.cavity_apex_height_mm, heart.base_height_mm,
                                  heart.frame.anterior_sign);
  spdlog::info("imported {}: {} nodes, {} tetrahedra, {} boundary faces", base, n, heart.tets.rows(), faces.size());
  return heart;
}

TetMesh to_opencarp(const Heart& heart) {
  if (heart.tets.rows() == 0) throw InputError("heart: has no tetrahedra to export");
  TetMesh mesh;
  mesh.points = heart.nodes * 1e3;  // openCARP works in µm
  mesh.tets = heart.tets;
  mesh.fibres.resize(heart.tets.rows(), 3);
  mesh.tags.resize(static_cast<size_t>(heart.tets.rows()));
  static constexpr std::int32_t kTagOfRegion[3] = {kLvTag, kRvTag, kSeptumTag};
  for (long t = 0; t < heart.tets.rows(); ++t) {
    std::array<int, 3> votes{0, 0, 0};
    Eigen::Vector3d fibre = Eigen::Vector3d::Zero();
    for (int c = 0; c < 4; ++c) {
      const long v = heart.tets(t, c);
      ++votes[heart.region[static_cast<size_t>(v)]];
      const Eigen::Vector3d f = heart.fibres.row(v).transpose();
      fibre += fibre.dot(f) < 0.0 ? -f : f;
    }
    mesh.tags[static_cast<size_t>(t)] = kTagOfRegion[std::max_element(votes.begin(), votes.end()) - votes.begin()];
    mesh.fibres.row(t) = fibre.normalized().transpose();
  }
  return mesh;
}

}  // namespace cardiobo
