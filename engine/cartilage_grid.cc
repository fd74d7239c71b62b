#include "engine/cartilage_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tessera {

void CheckCartilageGridGeometry(const CartilageGridGeometry& g) {
  if (!(g.piece_size > 0.0 && g.thickness > 0.0 && g.density > 0.0 && g.patch_radius >= 0.0) ||
      !std::isfinite(g.piece_size + g.thickness + g.density + g.patch_radius))
    throw std::invalid_argument(
        "BuildCartilageGrid: piece_size, thickness and density must be > 0, patch_radius >= 0");
  if (!(g.patch_radius / g.piece_size <= kMaxPatchRadiusOverPieceSize))
    throw std::invalid_argument("BuildCartilageGrid: patch_radius / piece_size must be at most " +
                                std::to_string(kMaxPatchRadiusOverPieceSize));
}

CartilageGrid BuildCartilageGrid(const CartilageGridGeometry& g) {
  CheckCartilageGridGeometry(g);
  const double s = g.piece_size, h = g.thickness;
  // The patch in pieces: centres (i s, j s) with i^2 + j^2 <= (r / s)^2,
  // compared in integers so that a centre on the circle (r = 2.5 mm, s =
  // 0.5 mm: (5, 0)) is built whatever the quotient's rounding (1e-9
  // relative, far above it).
  const double ratio = g.patch_radius / s;
  const long r2_cells = static_cast<long>(std::floor(ratio * ratio * (1.0 + 1e-9)));
  const int n = static_cast<int>(std::floor(std::sqrt(static_cast<double>(r2_cells))));
  CartilageGrid grid;
  grid.piece_size = s;
  grid.thickness = h;
  // A box s x s x h: mass rho s^2 h, inertia about its centre
  // m/12 diag(s^2 + h^2, s^2 + h^2, 2 s^2).
  const double mass = g.density * s * s * h;
  const Eigen::Vector3d inertia =
      mass / 12.0 * Eigen::Vector3d(s * s + h * h, s * s + h * h, 2.0 * s * s);
  std::vector<Eigen::Vector2i> cells;
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i)
      if (static_cast<long>(i) * i + static_cast<long>(j) * j <= r2_cells) cells.emplace_back(i, j);
  // Nearest the axis first (then by j, then i): the pieces an indenter
  // touches first are neighbours in the body order, which keeps a banded
  // step's bandwidth small while it touches only a few.
  std::sort(cells.begin(), cells.end(), [](const Eigen::Vector2i& a, const Eigen::Vector2i& b) {
    const int ra = a.squaredNorm(), rb = b.squaredNorm();
    if (ra != rb) return ra < rb;
    return a.y() != b.y() ? a.y() < b.y() : a.x() < b.x();
  });
  for (const Eigen::Vector2i& ij : cells) {
    const int i = ij.x(), j = ij.y();
    const double x = i * s, y = j * s;
    TissueSegment piece;
    piece.mass.volume = s * s * h;
    piece.mass.mass = mass;
    piece.mass.p_center_of_mass = Eigen::Vector3d(x, y, 0.5 * h);
    piece.mass.inertia_about_com = inertia.asDiagonal();
    TissueBond bond;
    bond.segment_i = static_cast<int>(grid.tissue.segments.size());
    bond.segment_j = CartilageGrid::kBone;
    bond.p_WoEo_W = Eigen::Vector3d(x, y, 0.0);
    bond.R_WE = Eigen::Matrix3d::Identity();
    grid.tissue.segments.push_back(std::move(piece));
    grid.bone_bonds.push_back(bond);
    grid.index.emplace_back(i, j);
  }
  return grid;
}

}  // namespace tessera
