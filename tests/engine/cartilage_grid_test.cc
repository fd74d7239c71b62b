#include "engine/cartilage_grid.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

namespace tessera {
namespace {

// Mass and inertia are a few products of the inputs: rounding only.
constexpr double kRelativeTolerance = 1e-12;

CartilageGridGeometry OneMillimetrePatch() {
  CartilageGridGeometry g;
  g.piece_size = 0.5e-3;
  g.thickness = 2.0e-3;
  g.patch_radius = 1.0e-3;
  g.density = 1100.0;
  return g;
}

TEST(CartilageGridTest, PiecesWithinThePatchRadius) {
  // Centres (i s, j s) with i^2 + j^2 <= (1 mm / 0.5 mm)^2 = 4: i = 0 has
  // j = -2..2 (5), i = +-1 has j = -1..1 (3 each), i = +-2 has j = 0 (1
  // each): 13 pieces.
  const CartilageGrid grid = BuildCartilageGrid(OneMillimetrePatch());
  ASSERT_EQ(grid.tissue.segments.size(), 13u);
  ASSERT_EQ(grid.bone_bonds.size(), 13u);
  ASSERT_EQ(grid.index.size(), 13u);
  EXPECT_TRUE(grid.tissue.bonds.empty());
  int on_axis = 0;
  for (size_t k = 0; k < grid.index.size(); ++k) {
    const Eigen::Vector2i ij = grid.index[k];
    EXPECT_LE(ij.squaredNorm(), 4);
    const Eigen::Vector3d c = grid.tissue.segments[k].mass.p_center_of_mass;
    EXPECT_DOUBLE_EQ(c.x(), ij.x() * 0.5e-3);
    EXPECT_DOUBLE_EQ(c.y(), ij.y() * 0.5e-3);
    EXPECT_DOUBLE_EQ(c.z(), 1.0e-3);  // mid-height of the 2 mm layer
    if (ij == Eigen::Vector2i::Zero()) ++on_axis;
  }
  EXPECT_EQ(on_axis, 1);
}

TEST(CartilageGridTest, BoxMassPropertiesAndBoneBonds) {
  // m = rho s^2 h = 1100 * (0.5e-3)^2 * 2e-3 = 5.5e-7 kg; I = m/12 diag(s^2
  // + h^2, s^2 + h^2, 2 s^2).
  const CartilageGridGeometry g = OneMillimetrePatch();
  const CartilageGrid grid = BuildCartilageGrid(g);
  const double m = 1100.0 * 0.25e-6 * 2e-3;
  double total = 0.0;
  for (size_t k = 0; k < grid.tissue.segments.size(); ++k) {
    const MassProperties& mp = grid.tissue.segments[k].mass;
    EXPECT_NEAR(mp.mass, m, kRelativeTolerance * m);
    EXPECT_NEAR(mp.volume, 0.25e-6 * 2e-3, kRelativeTolerance * 0.5e-9);
    const double ixx = m / 12.0 * (0.25e-6 + 4e-6), izz = m / 12.0 * 0.5e-6;
    EXPECT_NEAR(mp.inertia_about_com(0, 0), ixx, kRelativeTolerance * ixx);
    EXPECT_NEAR(mp.inertia_about_com(1, 1), ixx, kRelativeTolerance * ixx);
    EXPECT_NEAR(mp.inertia_about_com(2, 2), izz, kRelativeTolerance * izz);
    EXPECT_EQ(mp.inertia_about_com(0, 1), 0.0);
    total += mp.mass;
    // The bond sits at the centre of the piece's base, on the bone.
    const TissueBond& b = grid.bone_bonds[k];
    EXPECT_EQ(b.segment_i, static_cast<int>(k));
    EXPECT_EQ(b.segment_j, CartilageGrid::kBone);
    EXPECT_DOUBLE_EQ(b.p_WoEo_W.x(), mp.p_center_of_mass.x());
    EXPECT_DOUBLE_EQ(b.p_WoEo_W.y(), mp.p_center_of_mass.y());
    EXPECT_EQ(b.p_WoEo_W.z(), 0.0);
    EXPECT_TRUE(b.R_WE.isIdentity());
  }
  EXPECT_NEAR(total, 13 * m, kRelativeTolerance * 13 * m);
}

TEST(CartilageGridTest, NearestTheAxisFirst) {
  // Piece 0 on the axis, then the four at distance s, the four at s sqrt(2),
  // the four at 2 s: |(i, j)|^2 never decreases along the order.
  const CartilageGrid grid = BuildCartilageGrid(OneMillimetrePatch());
  EXPECT_EQ(grid.index[0], Eigen::Vector2i::Zero());
  for (size_t k = 1; k < grid.index.size(); ++k)
    EXPECT_LE(grid.index[k - 1].squaredNorm(), grid.index[k].squaredNorm()) << k;
  EXPECT_EQ(grid.index[4].squaredNorm(), 1);
  EXPECT_EQ(grid.index[5].squaredNorm(), 2);
  EXPECT_EQ(grid.index[12].squaredNorm(), 4);
}

TEST(CartilageGridTest, CentresOnTheCircleAreBuiltWhateverTheRounding) {
  // r = 5 s for s in 0.1, 0.3, 0.7 mm (quotients that do not come out as 5
  // exactly in floating point) and 0.5 mm: the lattice points with i^2 + j^2
  // <= 25 are 81 (1 + 4 * (5 + 4 + 4 + 4 + 3) = 81: per quadrant row j = 0..4
  // the counts 5, 4, 4, 4, 3 off the axis, plus the centre).
  for (double s_mm : {0.1, 0.3, 0.5, 0.7}) {
    CartilageGridGeometry g = OneMillimetrePatch();
    g.piece_size = s_mm * 1e-3;
    g.patch_radius = 5 * s_mm * 1e-3;
    EXPECT_EQ(BuildCartilageGrid(g).tissue.segments.size(), 81u) << s_mm;
  }
}

TEST(CartilageGridTest, ZeroPatchRadiusIsOnePiece) {
  CartilageGridGeometry g = OneMillimetrePatch();
  g.patch_radius = 0.0;
  EXPECT_EQ(BuildCartilageGrid(g).tissue.segments.size(), 1u);
}

TEST(CartilageGridTest, BadGeometryThrows) {
  for (int field = 0; field < 4; ++field) {
    CartilageGridGeometry g = OneMillimetrePatch();
    double* values[] = {&g.piece_size, &g.thickness, &g.density, &g.patch_radius};
    *values[field] = field == 3 ? -1e-3 : 0.0;
    EXPECT_THROW(BuildCartilageGrid(g), std::invalid_argument) << field;
  }
  CartilageGridGeometry g = OneMillimetrePatch();
  g.thickness = NAN;
  EXPECT_THROW(BuildCartilageGrid(g), std::invalid_argument);
  g = OneMillimetrePatch();
  g.patch_radius = 1.0;  // 1 m of 0.5 mm pieces: 1.2e7 pieces
  EXPECT_THROW(BuildCartilageGrid(g), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
