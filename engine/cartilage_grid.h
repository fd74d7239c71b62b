#pragma once
// A cartilage layer as a grid of rigid pieces on the bone (thesis 3.3,
// "Cartilage Model"): the layer, flat and of uniform thickness h (the thesis
// assumes curvature does not matter at an indentation site), is cut into
// square pieces of side s (0.5 mm in the thesis). Each piece is bonded to the
// bone at its base; the bone is the world (it does not move).
//
// Frame W: the bone's surface is the plane z = 0, the cartilage fills
// 0 <= z <= h, its free surface z = h faces +z; the indentation axis is the
// z axis. Piece (i, j) has its centre at (i s, j s) (so one piece is centred
// on the axis); every piece whose centre lies within patch_radius of the
// axis (i^2 + j^2 <= (patch_radius / s)^2, to 1e-9 relative) is built, nearest the axis first (ties by j, then i), so piece 0 is
// the one on the axis. Units SI.
//
// Bonds: one per piece, between the piece (TissueBond::segment_i, which gets
// +F of the element law) and the bone (segment_j = kBone), with its marker
// frame E at the centre of the piece's base, (i s, j s, 0), axes along W
// (theta = x, r = y, z = z: the layer's normal is the element's z axis). A
// rig either makes each bond a field element or holds the pieces fixed to
// the bone (as the thesis's model does: its compliance is the contact's).
// Bonds between neighbouring pieces (the layer's shear) are not built yet;
// TissueModel::bonds is where they will go.
#include <vector>

#include <Eigen/Dense>

#include "engine/tissue_model.h"

namespace tessera {

// Ranges (BuildCartilageGrid throws std::invalid_argument outside them):
// every length and the density > 0, patch_radius >= 0, patch_radius /
// piece_size <= 316 (about 3e5 pieces).
struct CartilageGridGeometry {
  double piece_size = 0.5e-3;   // m, s: the square pieces' side (thesis 3.3)
  double thickness = 2.3e-3;    // m, h (Table 11's sites: 2.14-2.56 mm)
  double patch_radius = 2.5e-3; // m, pieces whose centres lie within it
  double density = 1100.0;      // kg/m^3 (1.1e-9 t/mm^3, as the meniscus)
};

struct CartilageGrid {
  // The pieces as segments (mass properties of a box s x s x h, no surface
  // samples: the indenter tests the piece's top face); `tissue.bonds` the
  // piece-to-piece bonds (none yet).
  TissueModel tissue;
  std::vector<TissueBond> bone_bonds;  // one per piece, in piece order
  std::vector<Eigen::Vector2i> index;  // (i, j) of each piece
  double piece_size = 0.0;             // m
  double thickness = 0.0;              // m
  static constexpr int kBone = -1;     // TissueBond::segment_j of a bone bond
};

// patch_radius / piece_size at most this: about 3.1e5 pieces.
inline constexpr double kMaxPatchRadiusOverPieceSize = 316.0;

// @throws std::invalid_argument for a geometry outside the ranges above.
void CheckCartilageGridGeometry(const CartilageGridGeometry& geometry);
// @throws std::invalid_argument as CheckCartilageGridGeometry.
CartilageGrid BuildCartilageGrid(const CartilageGridGeometry& geometry);

}  // namespace tessera
